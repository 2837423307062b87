# Benchmarks (Google Benchmark): speed targets are checked here, not in the
# test run. `scripts/bench.sh` builds and runs them.
find_package(benchmark REQUIRED)

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE wood3d_sim wood3d_pipeline benchmark::benchmark wood3d_warnings)
