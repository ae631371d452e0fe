# Transport probes (docs/api.md "Security", "Transport"): raw sockets against the real shiptwin-server on loopback, driven by
# /usr/bin/python3 (no client library: the probes send what libraries refuse to). Labels
# `probe;integration;server`, so the README's test command, `ctest -L integration` and the TSan
# run of the server tests (`ctest -L server`) all include them. Each test bounds its own waits.
foreach(probe http_transport http_edge websocket_protocol)
  shiptwin_add_server_script(probe.${probe} ${CMAKE_CURRENT_SOURCE_DIR}/test_${probe}.py 300
    LABELS probe integration server ENV "SHIPTWIN_DIST_DIR=${PROJECT_BINARY_DIR}/web_static/dist")
endforeach()
