# server: shiptwin-server (Beast/Asio). Only listener, http_session, websocket_session and
# signalk_session (both on ws_session_base.h), nmea_stream, nmea_tcp, server and probe include
# Beast/Asio (build time); router, registry, scheduler, config, metrics, logging, static files,
# the edge policy (keys, origins, rate limit) and the snapshotter are plain C++ and unit-tested
# without sockets. fault_injection.cpp is not here: it is compiled only into test binaries, with
# SHIPTWIN_FAULT_INJECTION (tests/unit/server/CMakeLists.txt).
add_library(shiptwin_server_lib STATIC
  config.cpp
  logging.cpp
  prometheus.cpp
  history_ring.cpp
  stream_sink.cpp
  twin_entry.cpp
  measured.cpp
  cost_model.cpp
  scheduler.cpp
  twin_registry.cpp
  static_files.cpp
  router.cpp
  jobs.cpp
  signalk_rest.cpp
  signalk_session.cpp
  http_policy.cpp
  snapshotter.cpp
  server_state.cpp
  listener.cpp
  http_session.cpp
  websocket_session.cpp
  nmea_stream.cpp
  nmea_tcp.cpp
  server.cpp
  probe.cpp)
target_include_directories(shiptwin_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shiptwin_server_lib PUBLIC shiptwin_api Boost::headers Threads::Threads
                                                 shiptwin_flags)

add_executable(shiptwin-server main.cpp)
target_link_libraries(shiptwin-server PRIVATE shiptwin_server_lib)
