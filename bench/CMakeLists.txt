# Benchmarks: figures, not tests. The whole suite: scripts/bench.sh (docs/performance.md).
#   core_bench        Google Benchmark micro benchmarks of core/ and api/ (--benchmark_format=json)
#   shiptwin-loadgen  the suite's load client: creates twins over REST, opens WebSocket streams,
#                     measures frames/s, tick -> client latency and CPU (bench/clients/)
add_executable(core_bench core_bench.cpp)
target_include_directories(core_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(core_bench PRIVATE shiptwin_core shiptwin_api benchmark::benchmark
                                         shiptwin_flags)

add_executable(shiptwin-loadgen clients/loadgen.cpp)
# shiptwin_api for the binary telemetry frame's decoder (--binary).
target_link_libraries(shiptwin-loadgen PRIVATE shiptwin_api Boost::headers
                                               nlohmann_json::nlohmann_json Threads::Threads
                                               shiptwin_flags)

# Bit-identity guard for performance work on core/: one hash per twin over every tick's state,
# telemetry and metrics (run before and after a change and compare).
add_executable(core_fingerprint core_fingerprint.cpp)
target_link_libraries(core_fingerprint PRIVATE shiptwin_core shiptwin_flags)

# The suite's allocation counter: LD_PRELOAD=libshiptwin_alloc_count.so with
# SHIPTWIN_ALLOC_COUNT_FILE (allocations per delivered frame in the fan-out and stream rows).
add_library(shiptwin_alloc_count SHARED alloc_count.cpp)
target_link_libraries(shiptwin_alloc_count PRIVATE shiptwin_flags)
