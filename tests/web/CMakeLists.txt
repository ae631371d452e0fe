# Unit tests of the dashboard's pure modules (web_static/js: the OpenAPI -> form-field mapping,
# formatting and sea-state labels, the telemetry column store, the reconnect back-off, the wave
# arrow) under Node's own test runner, `node --test` (Node 18 and 20; no npm package needed).
# scripts/test.sh also runs them on their own before the build (a second and a half).
find_program(SHIPTWIN_NODE NAMES node nodejs)
if(NOT SHIPTWIN_NODE)
  set(SHIPTWIN_NODE node)  # not found now: ctest reports it, which is right (the test must run)
endif()
file(GLOB _web_unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.test.mjs)
add_test(NAME web_unit COMMAND ${SHIPTWIN_NODE} --test ${_web_unit_tests}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_unit PROPERTIES LABELS "unit;web" TIMEOUT 120)
