# Benchmarks (Google Benchmark): run by hand, never as tests. See docs/benchmarks.md.
find_package(benchmark REQUIRED)
add_executable(eyeray_bench bench_truth.cpp)
target_link_libraries(eyeray_bench PRIVATE eyeray benchmark::benchmark)
target_compile_definitions(eyeray_bench PRIVATE EYERAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(eyeray_bench_render bench_render.cpp)
target_link_libraries(eyeray_bench_render PRIVATE eyeray benchmark::benchmark)
target_compile_definitions(eyeray_bench_render PRIVATE EYERAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
