# Placeholder until the folder gets its sources.
add_library(digihyd_core INTERFACE)
add_library(digihyd::core ALIAS digihyd_core)
target_include_directories(digihyd_core INTERFACE ${PROJECT_SOURCE_DIR})
