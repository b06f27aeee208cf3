cmake_minimum_required(VERSION 3.25)
project(digihyd VERSION 0.1.0 LANGUAGES CXX)

option(DIGIHYD_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DIGIHYD_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DIGIHYD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DIGIHYD_WERROR "Treat warnings as errors" OFF)
# Studies across `mpirun -n K` ranks (OpenMPI: libopenmpi-dev, openmpi-bin). Without it the
# study engine still uses every core of one machine.
option(DIGIHYD_WITH_MPI "Spread studies over MPI ranks" OFF)
option(DIGIHYD_BUILD_PYTHON "Build the Python module in python/ (pybind11)" OFF)
option(DIGIHYD_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang; ASan + UBSan)" OFF)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(DIGIHYD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

if(DIGIHYD_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DIGIHYD_BUILD_FUZZ needs clang (libFuzzer): "
                        "CXX=clang++-14 cmake -DDIGIHYD_BUILD_FUZZ=ON ... (scripts/fuzz does it)")
  endif()
  # Coverage for libFuzzer in every target; a sanitizer report aborts the run.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(DigihydHelpers)
include(DigihydInstall)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Threads REQUIRED)
find_package(NLopt REQUIRED)  # libnlopt-cxx-dev: the tune and sizing optimizers
if(DIGIHYD_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

# Dependencies point one way: core <- plant, valvebank <- mbdc <- sim <- calibration, study
# <- size, cli.
add_subdirectory(core)
add_subdirectory(plant)
add_subdirectory(valvebank)
add_subdirectory(mbdc)
add_subdirectory(sim)
add_subdirectory(calibration)
add_subdirectory(study)
add_subdirectory(size)
add_subdirectory(cli)
if(DIGIHYD_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# After every folder: digihyd::digihyd, the exported targets and the package files.
digihyd_install_package()
digihyd_package_deb()

if(DIGIHYD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

# The libFuzzer targets, or in a test build their replay of fuzz/regressions as ctests.
if(DIGIHYD_BUILD_FUZZ OR DIGIHYD_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()

if(DIGIHYD_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
