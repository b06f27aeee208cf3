add_executable(bench_size size_bench.cpp)
target_link_libraries(bench_size PRIVATE digihyd::size benchmark::benchmark)
target_compile_definitions(bench_size PRIVATE DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
digihyd_target_settings(bench_size)
