# server unit tests: no sockets (router, registry, scheduler, config, queue policy, history ring,
# metrics text, logging), plus the allocation-free wake path.
shiptwin_add_gtest(server_tests
  SOURCES config_test.cpp history_ring_test.cpp stream_sink_test.cpp prometheus_test.cpp
          router_test.cpp scheduler_test.cpp logging_test.cpp
  LIBS shiptwin_server_lib
  LABELS unit server)

# Separate binary: it replaces the global operator new to count allocations.
shiptwin_add_gtest(server_wake_tests
  SOURCES wake_test.cpp alloc_counter.cpp
  LIBS shiptwin_server_lib
  LABELS unit server)
