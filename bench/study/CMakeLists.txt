add_executable(bench_study study_runner_bench.cpp)
target_link_libraries(bench_study PRIVATE digihyd::study benchmark::benchmark)
target_compile_definitions(bench_study PRIVATE DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
digihyd_target_settings(bench_study)
