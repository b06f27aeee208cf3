# ctest install_package: cmake -DBUILD_DIR=... -DCONSUMER_DIR=... -DWORK_DIR=... -DGENERATOR=...
#                               -P install_test.cmake
# Installs the build into a temporary prefix, moves the prefix (nothing may point back at the
# build or the source tree), runs the installed program on its default configurations, then
# configures, builds and runs the consumer project (tests/install/) against the moved package.

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT status EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${status}): ${cmd}\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(staged ${WORK_DIR}/staged)
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${staged})
file(RENAME ${staged} ${prefix})

foreach(f bin/digihyd share/digihyd/configs/w20-exhaust-3p3.yaml
          share/digihyd/configs/thesis-linear.yaml include/digihyd/core/config.h
          include/digihyd/plant/actuator_plant-inl.h lib/cmake/digihyd/digihydConfig.cmake
          lib/cmake/digihyd/digihydConfigVersion.cmake lib/cmake/digihyd/digihydTargets.cmake
          share/bash-completion/completions/digihyd)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB_RECURSE package_files ${prefix}/lib/cmake/digihyd/*.cmake)
foreach(f IN LISTS package_files)
  file(READ ${f} text)
  foreach(tree ${BUILD_DIR} ${SOURCE_DIR} ${staged})
    string(FIND "${text}" "${tree}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "${f} names ${tree}")
    endif()
  endforeach()
endforeach()

# The installed program finds its shipped configurations next to itself.
set(ENV{DIGIHYD_DATA_DIR} "")
run(${prefix}/bin/digihyd linearize --json)
string(FIND "${out}" "\"config\": \"${prefix}/share/digihyd/configs/thesis-linear.yaml\"" at)
if(at EQUAL -1)
  message(FATAL_ERROR "installed linearize did not use the installed configuration:\n${out}")
endif()
run(${prefix}/bin/digihyd --version)
if(NOT out MATCHES "^[0-9]+\\.[0-9]+\\.[0-9]+")
  message(FATAL_ERROR "digihyd --version printed '${out}'")
endif()

run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/consumer -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run(${WORK_DIR}/consumer/consumer)
message(STATUS "${out}")
file(REMOVE_RECURSE ${WORK_DIR})
