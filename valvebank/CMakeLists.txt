# On/off valves, digital flow control units (valve banks), codings and flow-state tables
# (valve-banks.md). plant: the scalar helpers of the templated switching law (valve_switching.h).
digihyd_add_library(valvebank
  SOURCES
    on_off_valve.cpp
    coding.cpp
    flow_state_table.cpp
    valve_bank.cpp
    bank_config.cpp
  DEPS digihyd::core digihyd::plant)
