# Benchmarks: every tests/bench/bench_*.cpp goes into one Google Benchmark binary,
# `pipescan_bench`, run by `make bench` (tests/bench/run.sh). No file defines main():
# benchmark::benchmark_main provides it.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
if(bench_sources)
  add_executable(pipescan_bench ${bench_sources})
  target_link_libraries(pipescan_bench PRIVATE pipescan_core benchmark::benchmark benchmark::benchmark_main)
endif()

# The heat-map benchmark's generator and parse baseline (tests/bench/pipeline_heatmap.sh).
add_executable(gen_rings ${CMAKE_CURRENT_SOURCE_DIR}/gen_rings.cpp)
target_link_libraries(gen_rings PRIVATE pipescan_core)
