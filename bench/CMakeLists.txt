# Google Benchmark programs: one per folder of the library.
foreach(folder core plant valvebank mbdc sim calibration study size)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
endforeach()
