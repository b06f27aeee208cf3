add_executable(bench_plant plant_bench.cpp)
target_link_libraries(bench_plant PRIVATE digihyd::plant benchmark::benchmark)
digihyd_target_settings(bench_plant)

# CVODES (SUNDIALS, Debian libsundials-dev) against the simulator's integrators: built only
# where SUNDIALS is installed (scripts/install-deps installs it).
find_package(SUNDIALS 6 CONFIG QUIET)
if(SUNDIALS_FOUND)
  add_executable(bench_plant_cvode cvode_comparison_bench.cpp cvode_integrator.cpp)
  target_link_libraries(bench_plant_cvode PRIVATE digihyd::plant benchmark::benchmark
                        SUNDIALS::cvodes SUNDIALS::nvecserial SUNDIALS::sunmatrixdense
                        SUNDIALS::sunlinsoldense)
  digihyd_target_settings(bench_plant_cvode)
else()
  message(STATUS "SUNDIALS not found: bench_plant_cvode is not built")
endif()
