# Benchmarks (Google Benchmark): speed targets are checked here, not in the
# test run. `scripts/bench.sh` builds and runs them.
find_package(benchmark REQUIRED)

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE wood3d_sim wood3d_pipeline opencv_imgproc benchmark::benchmark wood3d_warnings)

# Not a benchmark of speed alone: the pipeline's accuracy against ground truth
# on a simulated stack, with its per-section timings (see docs/pipeline.md).
add_executable(eval_pipeline eval_pipeline.cpp)
target_link_libraries(eval_pipeline PRIVATE wood3d_sim wood3d_pipeline opencv_imgproc wood3d_warnings)

# The daemon's per-cycle overhead and the durable persist of a section.
add_executable(bench_daemon bench_daemon.cpp)
target_link_libraries(bench_daemon PRIVATE wood3d_acquisition wood3d_sim benchmark::benchmark wood3d_warnings)

# The mesh targets: hex streaming speed and memory, TetGen time and quality,
# the octree's element count (figures in docs/meshes.md). A plain program:
# each case runs once, on purpose (minutes, and memory peaks per process).
add_executable(bench_mesh bench_mesh.cpp)
target_link_libraries(bench_mesh PRIVATE wood3d_mesh wood3d_sim wood3d_warnings)

# The per-section anatomy measures (issue 17: <= 10 ms per 1280x1024 section),
# beside the render reference in the same run (docs/anatomy.md).
add_executable(bench_anatomy bench_anatomy.cpp)
target_link_libraries(bench_anatomy PRIVATE wood3d_anatomy wood3d_sim opencv_imgproc benchmark::benchmark wood3d_warnings)
# The 3D anatomy measures of a 200-section session (issue 17: <= 2 min, <= 2x
# the volume's memory), one run under /usr/bin/time -v (docs/anatomy.md).
add_executable(bench_anatomy_volume bench_anatomy_volume.cpp)
target_link_libraries(bench_anatomy_volume PRIVATE wood3d_anatomy wood3d_sim opencv_core wood3d_warnings)
