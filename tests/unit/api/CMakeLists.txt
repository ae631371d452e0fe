# The hostile-input table, as a library so that server tests can send the same rows
# through the router (tests/unit/api is added before tests/unit/server).
add_library(shiptwin_hostile_inputs STATIC hostile_inputs.cpp)
target_include_directories(shiptwin_hostile_inputs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shiptwin_hostile_inputs PUBLIC shiptwin_api shiptwin_flags)

shiptwin_add_gtest(api_tests
  SOURCES json_body_test.cpp twin_codec_test.cpp requests_test.cpp views_test.cpp
          routes_openapi_test.cpp scenario_test.cpp stream_messages_test.cpp sim_tools_test.cpp
          snapshot_test.cpp hostile_inputs_test.cpp telemetry_binary_test.cpp
          snapshot_file_test.cpp nmea_test.cpp
          snapshot_file_test.cpp signalk_test.cpp measurements_test.cpp track_test.cpp
          polar_test.cpp
  LIBS shiptwin_api shiptwin_sim_lib shiptwin_hostile_inputs
  LABELS unit api)

# The OpenAPI document lints clean with the pinned @redocly/cli (skipped without node_modules).
add_test(NAME api.openapi_lint
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/openapi_lint.sh $<TARGET_FILE:shiptwin-openapi>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(api.openapi_lint PROPERTIES LABELS "unit;api" SKIP_RETURN_CODE 77 TIMEOUT 120)

# shiptwin-sim run, as processes: identical CSVs for the same seed; bad scenarios exit 2.
add_test(NAME api.sim_determinism
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim_determinism.sh $<TARGET_FILE:shiptwin-sim>)
set_tests_properties(api.sim_determinism PROPERTIES LABELS "unit;api" TIMEOUT 120)
