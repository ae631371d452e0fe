#include "api/json_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>

namespace shiptwin::api {

using nlohmann::json;

void AppendJsonNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  // Integral values below 1e15 (most configuration values): the digits and ".0", as nlohmann's
  // layout prints every integral value with at most 15 digits before the point.
  if (std::fabs(value) < 1e15 && value == std::trunc(value) &&
      !(value == 0 && std::signbit(value))) {
    char buf[24];
    const auto res = std::to_chars(buf, buf + sizeof buf, static_cast<int64_t>(value));
    out.append(buf, res.ptr);
    out += ".0";
    return;
  }
  // The shortest round-trip digits (std::to_chars, scientific: "d.ddde+XX"), laid out as
  // nlohmann's dtoa_impl::format_buffer lays out grisu2's digits (min_exp -4, max_exp 15).
  char sci[40];
  const auto res = std::to_chars(sci, sci + sizeof sci, value, std::chars_format::scientific);
  const char* p = sci;
  const char* end = res.ptr;
  char digits[24];
  int k = 0;
  const bool negative = *p == '-';
  if (negative) ++p;
  for (; p < end && *p != 'e'; ++p) {
    if (*p != '.') digits[k++] = *p;
  }
  int exp10 = 0;
  std::from_chars(p + (p[1] == '+' ? 2 : 1), end, exp10);  // "e+XX" / "e-XX"
  const int n = exp10 + 1;                                 // the decimal point sits after n digits
  char buf[48];
  char* o = buf;
  if (negative) *o++ = '-';
  if (k <= n && n <= 15) {  // 1234500.0
    o = std::copy(digits, digits + k, o);
    o = std::fill_n(o, n - k, '0');
    *o++ = '.';
    *o++ = '0';
  } else if (0 < n && n <= 15) {  // 1234.5
    o = std::copy(digits, digits + n, o);
    *o++ = '.';
    o = std::copy(digits + n, digits + k, o);
  } else if (-4 < n && n <= 0) {  // 0.0012345
    *o++ = '0';
    *o++ = '.';
    o = std::fill_n(o, -n, '0');
    o = std::copy(digits, digits + k, o);
  } else {  // 1.2345e+20, 1e-05
    *o++ = digits[0];
    if (k > 1) {
      *o++ = '.';
      o = std::copy(digits + 1, digits + k, o);
    }
    *o++ = 'e';
    int e = n - 1;
    *o++ = e < 0 ? '-' : '+';
    if (e < 0) e = -e;
    if (e < 10) *o++ = '0';
    o = std::to_chars(o, buf + sizeof buf, e).ptr;
  }
  out.append(buf, o);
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
