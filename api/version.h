// Version facts answered by GET /api/v1/version and printed by the command-line tools.
#pragma once

#include <nlohmann/json.hpp>

namespace shiptwin::api {

inline constexpr const char* kApiVersion = "v1";
// {"version", "api_version", "schema_version", "build": {"compiler", "type"}}
nlohmann::json VersionJson();

}  // namespace shiptwin::api
