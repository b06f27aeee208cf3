# A project outside the digihyd tree, built against the installed package by install_test.cmake.
# Its first lines are all a consumer needs:
cmake_minimum_required(VERSION 3.25)
project(digihyd_consumer LANGUAGES CXX)
find_package(digihyd 0.1 CONFIG REQUIRED COMPONENTS core plant valvebank mbdc sim)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE digihyd::digihyd)

# The package tells where its shipped configurations are.
target_compile_definitions(consumer PRIVATE DIGIHYD_CONFIG_DIR="${digihyd_CONFIG_DIR}")
# Every folder's library is a target of its own.
foreach(folder core plant valvebank mbdc sim calibration)
  if(NOT TARGET digihyd::${folder})
    message(FATAL_ERROR "the digihyd package has no target digihyd::${folder}")
  endif()
endforeach()
