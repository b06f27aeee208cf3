# The study engine: many simulations on every core and, with DIGIHYD_WITH_MPI, across mpirun
# ranks, with resumable results.
digihyd_add_library(study
  SOURCES
    envelope.cpp
    grid_heatmap.cpp
    interrupt.cpp
    operating_grid.cpp
    progress.cpp
    rank_group.cpp
    result_store.cpp
    simulation_job.cpp
    study_job.cpp
    sweep.cpp
    study_runner.cpp
    tune.cpp
  DEPS
    digihyd::sim NLopt::nlopt yaml-cpp Threads::Threads fmt::fmt nlohmann_json::nlohmann_json)
if(DIGIHYD_WITH_MPI)
  target_link_libraries(digihyd_study PRIVATE MPI::MPI_CXX)
  target_compile_definitions(digihyd_study PRIVATE DIGIHYD_WITH_MPI)
endif()
