#include "api/json_text.h"

#include <cmath>
#include <cstdint>

namespace shiptwin::api {

using nlohmann::json;

void AppendShortestDouble(std::string& out, double value) {
  char buf[32];
  out.append(buf, std::to_chars(buf, buf + sizeof buf, value).ptr);
}

void AppendJsonNumber(std::string& out, double value) {
  if (std::isfinite(value)) {
    AppendShortestDouble(out, value);
  } else {
    out += "null";
  }
}

size_t Utf8Sequence(std::string_view s, size_t i, bool& valid) {
  const auto c = static_cast<unsigned char>(s[i]);
  valid = false;
  if (c < 0xC2 || c > 0xF4) return 1;
  const size_t n = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : 2;
  size_t k = 1;
  for (; k < n && i + k < s.size(); ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    const unsigned lo = k > 1 ? 0x80 : c == 0xE0 ? 0xA0 : c == 0xF0 ? 0x90 : 0x80;
    const unsigned hi = k > 1 ? 0xBF : c == 0xED ? 0x9F : c == 0xF4 ? 0x8F : 0xBF;
    if (b < lo || b > hi) return k;
  }
  valid = k == n;
  return k;
}

void AppendJsonString(std::string& out, std::string_view s) {
  static constexpr char kHex[] = "0123456789abcdef";
  out.push_back('"');
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x80) {
      bool valid = false;
      const size_t n = Utf8Sequence(s, i, valid);
      out.append(valid ? s.substr(i, n) : std::string_view("\xEF\xBF\xBD"));
      i += n;
      continue;
    }
    ++i;
    switch (c) {
      case '"':
      case '\\':
        out.push_back('\\');
        out.push_back(static_cast<char>(c));
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          out += "\\u00";
          out.push_back(kHex[c >> 4]);
          out.push_back(kHex[c & 0xF]);
        } else {
          out.push_back(static_cast<char>(c));
        }
    }
  }
  out.push_back('"');
}

void AppendJsonMembers(std::string& out, std::span<const JsonMember> members) {
  for (const JsonMember& m : members) {
    out.push_back(',');
    AppendJsonKey(out, m.key);
    out += m.value_json;
  }
}

void AppendJsonValue(std::string& out, const json& value) {
  switch (value.type()) {
    case json::value_t::boolean:
      out += value.get<bool>() ? "true" : "false";
      return;
    case json::value_t::number_float:
      AppendJsonNumber(out, value.get<double>());
      return;
    case json::value_t::number_integer:
      AppendJsonInteger(out, value.get<int64_t>());
      return;
    case json::value_t::number_unsigned:
      AppendJsonInteger(out, value.get<uint64_t>());
      return;
    case json::value_t::string:
      AppendJsonString(out, value.get_ref<const std::string&>());
      return;
    case json::value_t::array:
    case json::value_t::object: {
      const bool object = value.is_object();
      out.push_back(object ? '{' : '[');
      for (auto it = value.begin(); it != value.end(); ++it) {
        if (it != value.begin()) out.push_back(',');
        if (object) {
          AppendJsonString(out, it.key());
          out.push_back(':');
        }
        AppendJsonValue(out, *it);
      }
      out.push_back(object ? '}' : ']');
      return;
    }
    default:  // null, binary, discarded
      out += "null";
      return;
  }
}

std::string JsonText(const json& value) {
  std::string out;
  AppendJsonValue(out, value);
  return out;
}

}  // namespace shiptwin::api
