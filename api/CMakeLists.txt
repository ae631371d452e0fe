# api: the wire contract (DTOs, strict JSON codec, validation with problem+json, units, views,
# routes, OpenAPI), snapshot codec. Depends on core/ and nlohmann-json only; no Boost, no exceptions
# escape, and no I/O except snapshot_file.cpp (the snapshot files of --state-dir).
set(_api_sources
  units.cpp
  problem.cpp
  json_body.cpp
  config_schema.cpp
  twin_codec.cpp
  polar.cpp
  requests.cpp
  json_text.cpp
  views.cpp
  scenario.cpp
  routes.cpp
  openapi.cpp
  sea_states.cpp
  signalk.cpp
  stream_messages.cpp
  telemetry_binary.cpp
  nmea.cpp
  measurements.cpp
  snapshot.cpp
  snapshot_file.cpp
  snapshot_v1.cpp
  version.cpp)
add_library(shiptwin_api ${_api_sources})
target_include_directories(shiptwin_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shiptwin_api PUBLIC shiptwin_core nlohmann_json::nlohmann_json shiptwin_flags)
# Only version.cpp sees the version facts, so changing them rebuilds one file.
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS
  "SHIPTWIN_VERSION=\"${PROJECT_VERSION}\";SHIPTWIN_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")
