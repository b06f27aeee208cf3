# Placeholder until the folder gets its sources.
add_library(digihyd_plant INTERFACE)
add_library(digihyd::plant ALIAS digihyd_plant)
target_include_directories(digihyd_plant INTERFACE ${PROJECT_SOURCE_DIR})
