#include "api/json_text.h"

#include <charconv>
#include <cmath>

namespace shiptwin::api {

using nlohmann::json;

void AppendJsonNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char buf[64];  // nlohmann's number buffer size
  char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, static_cast<size_t>(end - buf));
}

void AppendJsonStringDump(std::string& out, std::string_view s) {
  bool plain = true;
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    // Multi-byte UTF-8 (valid or not, which `replace` rewrites): nlohmann's own escaper.
    if (c >= 0x80) {
      out += json(std::string(s)).dump(-1, ' ', false, json::error_handler_t::replace);
      return;
    }
    plain = plain && c >= 0x20 && c != '"' && c != '\\';
  }
  if (plain) {  // nothing to escape (every key and enum value)
    out.push_back('"');
    out.append(s);
    out.push_back('"');
    return;
  }
  static constexpr char kHex[] = "0123456789abcdef";
  out.push_back('"');
  for (char ch : s) {
    switch (ch) {
      case '\b':
        out += "\\b";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\r':
        out += "\\r";
        break;
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      default: {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 0x20) {
          out += "\\u00";
          out.push_back(kHex[c >> 4]);
          out.push_back(kHex[c & 0xF]);
        } else {
          out.push_back(ch);
        }
      }
    }
  }
  out.push_back('"');
}

namespace {
template <class Int>
void AppendInteger(std::string& out, Int value) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, res.ptr);
}
}  // namespace

void AppendJsonValue(std::string& out, const json& value) {
  switch (value.type()) {
    case json::value_t::null:
      out += "null";
      return;
    case json::value_t::boolean:
      out += value.get<bool>() ? "true" : "false";
      return;
    case json::value_t::number_float:
      AppendJsonNumber(out, value.get<double>());
      return;
    case json::value_t::number_integer:
      AppendInteger(out, value.get<int64_t>());
      return;
    case json::value_t::number_unsigned:
      AppendInteger(out, value.get<uint64_t>());
      return;
    case json::value_t::string:
      AppendJsonStringDump(out, value.get_ref<const std::string&>());
      return;
    default:
      out += value.dump(-1, ' ', false, json::error_handler_t::replace);
      return;
  }
}

}  // namespace shiptwin::api
