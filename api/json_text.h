// JSON text written directly, as nlohmann's dump(-1, ' ', false, error_handler_t::replace)
// prints the same value (the form every REST body and stream message is sent in): members in the
// document's order, strings escaped as it escapes them, non-finite doubles as null, and doubles
// laid out as its formatter lays them out (0.1 -> "0.1", 7.0 -> "7.0", 1e-05 -> "1e-05") but
// with std::to_chars' shortest round-trip digits, which are ~1.5x faster than its grisu2 and
// differ from them in ~0.1 % of values (grisu2's are then longer or, of equal length, not the
// closest; both read back as the same double). For the hot views, which would otherwise build a
// document only to print it.
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace shiptwin::api {

// A member added to a written object: its key and its value as JSON text (e.g. from
// AppendJsonNumber).
struct JsonMember {
  std::string_view key;
  std::string_view value_json;
};

// json(value).dump(): "null" when not finite.
void AppendJsonNumber(std::string& out, double value);
// json(s).dump(-1, ' ', false, error_handler_t::replace).
void AppendJsonStringDump(std::string& out, std::string_view s);
// "key": for one of the code's own member names (plain ASCII, nothing to escape: the caller's
// promise, which the views' tests check against the documents).
inline void AppendJsonKey(std::string& out, std::string_view key) {
  out.push_back('"');
  out.append(key);
  out.append("\":", 2);
}
// value.dump(-1, ' ', false, error_handler_t::replace) for any value (scalars written directly).
void AppendJsonValue(std::string& out, const nlohmann::json& value);

}  // namespace shiptwin::api
