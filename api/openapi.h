// The OpenAPI 3.0.3 document of shiptwin's HTTP API, generated from routes.h (paths,
// operations, parameters, statuses) and config_schema.h (field types, ranges with exclusivity,
// enums, defaults, units in descriptions), with component schemas for the twin view, telemetry
// frame, metrics, events and problem details. Served at GET /api/v1/openapi.json; linted clean
// with the pinned @redocly/cli by a ctest.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace shiptwin::api {

nlohmann::json OpenApiDocument();
std::string OpenApiJson();  // the document, serialised once and cached; never throws

}  // namespace shiptwin::api
