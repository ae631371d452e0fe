// The one JSON text writer of the wire (docs/api.md "Conventions"): every REST body, stream
// message, event and problem is written with these. Numbers: std::to_chars' shortest round-trip
// form ("10", "0.1", "1e-05", "1.5e+20"), "null" when not finite; integers as integers. Strings:
// UTF-8 as is, '"', '\\' and control characters escaped (\b \f \n \r \t, else \u00XX), each
// invalid UTF-8 sequence replaced by U+FFFD (as nlohmann's error_handler_t::replace does). A
// nlohmann document is written through the same functions (AppendJsonValue), members in its
// (sorted) key order.
#pragma once

#include <charconv>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace shiptwin::api {

// A member added to a written object: its key and its value as JSON text.
struct JsonMember {
  std::string_view key;
  std::string_view value_json;
};

// std::to_chars' shortest round-trip form; "nan", "inf", "-inf" when not finite (CSV, Prometheus).
void AppendShortestDouble(std::string& out, double value);
// The same, "null" when not finite.
void AppendJsonNumber(std::string& out, double value);
template <class Int>
void AppendJsonInteger(std::string& out, Int value) {
  char buf[24];
  out.append(buf, std::to_chars(buf, buf + sizeof buf, value).ptr);
}
void AppendJsonString(std::string& out, std::string_view s);
// "key": for one of the code's own member names (plain ASCII, nothing to escape: the caller's
// promise, which the views' tests check).
inline void AppendJsonKey(std::string& out, std::string_view key) {
  out.push_back('"');
  out.append(key);
  out.append("\":", 2);
}
// ,"key":value for each member, in order.
void AppendJsonMembers(std::string& out, std::span<const JsonMember> members);
// Any nlohmann value (a binary value is written as null).
void AppendJsonValue(std::string& out, const nlohmann::json& value);
std::string JsonText(const nlohmann::json& value);

// The UTF-8 sequence at s[i] of a byte >= 0x80 (Unicode table 3-7): its length and valid =
// true when well formed, else the length of its longest valid prefix (at least 1 byte), which
// the writers replace as one U+FFFD.
size_t Utf8Sequence(std::string_view s, size_t i, bool& valid);

}  // namespace shiptwin::api
