# Micro benchmarks (Google Benchmark): figures, not tests. Run: build/release/bench/core_bench
add_executable(core_bench core_bench.cpp)
target_link_libraries(core_bench PRIVATE shiptwin_core benchmark::benchmark shiptwin_flags)
