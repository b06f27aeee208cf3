# tests/ mirrors the source folders: one GoogleTest file per source file.
foreach(folder core plant valvebank mbdc sim calibration study cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
endforeach()
