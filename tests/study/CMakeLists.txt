# One GoogleTest executable per source file of study/.
foreach(name envelope grid_heatmap interrupt operating_grid progress rank_group result_store
             simulation_job study_runner sweep tune)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.cpp)
    digihyd_add_test(study_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::study)
  endif()
endforeach()
target_compile_definitions(study_tune_test PRIVATE DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
