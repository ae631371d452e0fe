# Transport probes (docs/api.md "Security", "Transport"): raw sockets against the real shiptwin-server on loopback, driven by
# /usr/bin/python3 (no client library: the probes send what libraries refuse to). Labels
# `probe;integration;server`, so the README's test command, `ctest -L integration` and the TSan
# run of the server tests (`ctest -L server`) all include them. Each test bounds its own waits.
set(_env
  "SHIPTWIN_SERVER_BIN=$<TARGET_FILE:shiptwin-server>"
  "SHIPTWIN_STATIC_DIR=${PROJECT_SOURCE_DIR}/web_static"
  "SHIPTWIN_DIST_DIR=${PROJECT_BINARY_DIR}/web_static/dist"
  "SHIPTWIN_SANITIZER=${SHIPTWIN_SANITIZER}"
  "PYTHONDONTWRITEBYTECODE=1")
foreach(probe http_transport http_edge websocket_protocol)
  add_test(NAME probe.${probe}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_${probe}.py)
  set_tests_properties(probe.${probe} PROPERTIES
    LABELS "probe;integration;server" ENVIRONMENT "${_env}" TIMEOUT 300)
endforeach()
