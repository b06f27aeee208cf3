# Placeholder until the folder gets its sources.
add_library(digihyd_sim INTERFACE)
add_library(digihyd::sim ALIAS digihyd_sim)
target_include_directories(digihyd_sim INTERFACE ${PROJECT_SOURCE_DIR})
