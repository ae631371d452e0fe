# server unit tests: no sockets (router, registry, scheduler, config, queue policy, history ring,
# metrics text, logging, edge policy, limits, snapshots, telemetry publishing per format), plus
# the allocation-free wake path and the fault injector.
shiptwin_add_gtest(server_tests
  SOURCES config_test.cpp history_ring_test.cpp stream_sink_test.cpp prometheus_test.cpp
          router_test.cpp scheduler_test.cpp logging_test.cpp http_policy_test.cpp
          registry_limits_test.cpp router_hostile_test.cpp twin_entry_test.cpp
          snapshotter_test.cpp measured_test.cpp jobs_test.cpp
  LIBS shiptwin_server_lib shiptwin_hostile_inputs
  LABELS unit server)

# Separate binary: it replaces the global operator new to count allocations.
shiptwin_add_gtest(server_wake_tests
  SOURCES wake_test.cpp alloc_counter.cpp
  LIBS shiptwin_server_lib
  LABELS unit server)

# The fault injector (server/fault_injection.h) exists only in this test binary: the scheduler
# and what it uses are compiled again with SHIPTWIN_FAULT_INJECTION (plain C++, no Beast), so the
# shipped shiptwin-server has no injection hook at all.
add_library(shiptwin_server_faults STATIC
  ${PROJECT_SOURCE_DIR}/server/cost_model.cpp
  ${PROJECT_SOURCE_DIR}/server/scheduler.cpp
  ${PROJECT_SOURCE_DIR}/server/twin_registry.cpp
  ${PROJECT_SOURCE_DIR}/server/twin_entry.cpp
  ${PROJECT_SOURCE_DIR}/server/measured.cpp
  ${PROJECT_SOURCE_DIR}/server/history_ring.cpp
  ${PROJECT_SOURCE_DIR}/server/stream_sink.cpp
  ${PROJECT_SOURCE_DIR}/server/prometheus.cpp
  ${PROJECT_SOURCE_DIR}/server/fault_injection.cpp)
target_include_directories(shiptwin_server_faults PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(shiptwin_server_faults PUBLIC SHIPTWIN_FAULT_INJECTION)
target_link_libraries(shiptwin_server_faults PUBLIC shiptwin_api Threads::Threads shiptwin_flags)

shiptwin_add_gtest(server_fault_tests
  SOURCES fault_injection_test.cpp
  LIBS shiptwin_server_faults
  LABELS unit server)
