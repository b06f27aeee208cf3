digihyd_add_library(sim
  SOURCES
    closed_loop.cpp
    cycle_metrics.cpp
    event_energy.cpp
    variability.cpp
    repeatability.cpp
    fault_injection.cpp
    requirements.cpp
    run_config.cpp
    run_output.cpp
  DEPS
    digihyd::core digihyd::plant digihyd::valvebank digihyd::mbdc
    fmt::fmt nlohmann_json::nlohmann_json)
