// JSON text written directly, byte for byte as nlohmann's dump(-1, ' ', false,
// error_handler_t::replace) prints the same value (the form every REST body and stream message
// is sent in): doubles by nlohmann's own shortest round-trip formatter (grisu2: 0.1 -> "0.1",
// 7.0 -> "7.0", 1e-05 -> "1e-05"), non-finite ones as null, strings escaped as it escapes them.
// For the hot views, which would otherwise build a document only to print it.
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
// value.dump(-1, ' ', false, error_handler_t::replace) for any value (scalars written directly).
void AppendJsonValue(std::string& out, const nlohmann::json& value);

}  // namespace shiptwin::api
