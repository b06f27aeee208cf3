# Install layout and the CMake package (find_package(digihyd CONFIG)). Included by the top-level
# CMakeLists.txt before the folders; digihyd_install_package() runs after them, when every
# digihyd_add_library() call has recorded its folder.
#
#   bin/digihyd                               the program
#   lib/libdigihyd_<folder>.a                 one library per folder
#   include/digihyd/<folder>/*.h              its headers (#include "plant/actuator_plant.h")
#   lib/cmake/digihyd/                        digihydConfig.cmake, version file, targets
#   share/digihyd/configs/                    the shipped configurations
#   share/bash-completion/completions/digihyd

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(DIGIHYD_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/digihyd)
set(DIGIHYD_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/digihyd)
# The program finds its data relative to its own folder (core/data_dir.h); the build tree
# mirrors that layout with a link to the source configs.
file(RELATIVE_PATH DIGIHYD_RELATIVE_DATA_DIR /${CMAKE_INSTALL_BINDIR} /${DIGIHYD_INSTALL_DATADIR})

# Links <build>/<folder of the program>/<relative data dir>/configs to the source configs, so the
# program in the build tree finds them the way the installed one does.
function(digihyd_link_build_tree_data program_dir)
  cmake_path(APPEND program_dir ${DIGIHYD_RELATIVE_DATA_DIR} OUTPUT_VARIABLE data_dir)
  cmake_path(NORMAL_PATH data_dir)
  cmake_path(IS_PREFIX CMAKE_BINARY_DIR "${data_dir}" NORMALIZE inside)
  if(NOT inside)
    message(WARNING "digihyd: ${data_dir} is outside the build tree; the program there needs "
                    "DIGIHYD_DATA_DIR=${PROJECT_SOURCE_DIR}")
    return()
  endif()
  set(DIGIHYD_BUILD_TREE_DATA_DIR ${data_dir} CACHE INTERNAL "share/digihyd of the build tree")
  file(MAKE_DIRECTORY ${data_dir})
  if(NOT EXISTS ${data_dir}/configs)
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/configs ${data_dir}/configs SYMBOLIC)
  endif()
endfunction()

# The package that provides an imported target: the namespace of "Pkg::target", else the name
# itself ("yaml-cpp"). Empty for plain system libraries (m, pthread) and for digihyd's own.
function(digihyd_package_of item out)
  set(pkg "")
  if(item MATCHES "^\\$<" OR item MATCHES "^digihyd(::|_)")
    # generator expression or one of ours
  elseif(item MATCHES "^([A-Za-z0-9_.+-]+)::")
    set(pkg ${CMAKE_MATCH_1})
  elseif(TARGET ${item})
    get_target_property(imported ${item} IMPORTED)
    if(imported)
      set(pkg ${item})
    endif()
  endif()
  set(${out} ${pkg} PARENT_SCOPE)
endfunction()

function(digihyd_install_package)
  get_property(folders GLOBAL PROPERTY DIGIHYD_LIBRARIES)

  # digihyd::digihyd: every library.
  add_library(digihyd_all INTERFACE)
  add_library(digihyd::digihyd ALIAS digihyd_all)
  set_target_properties(digihyd_all PROPERTIES EXPORT_NAME digihyd)
  foreach(folder IN LISTS folders)
    target_link_libraries(digihyd_all INTERFACE digihyd_${folder})
  endforeach()
  install(TARGETS digihyd_all EXPORT digihydTargets)

  # find_dependency() for every package a library links (PUBLIC or PRIVATE: the libraries are
  # static, so a consumer links their private dependencies too).
  set(packages "")
  foreach(folder IN LISTS folders)
    get_target_property(links digihyd_${folder} LINK_LIBRARIES)
    foreach(item IN LISTS links)
      digihyd_package_of("${item}" pkg)
      if(pkg)
        list(APPEND packages ${pkg})
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES packages)
  set(DIGIHYD_FIND_DEPENDENCIES "")
  foreach(pkg IN LISTS packages)
    # At least the version this build used, when the package told it.
    string(APPEND DIGIHYD_FIND_DEPENDENCIES "find_dependency(${pkg} ${${pkg}_VERSION})\n")
  endforeach()
  string(REPLACE " )" ")" DIGIHYD_FIND_DEPENDENCIES "${DIGIHYD_FIND_DEPENDENCIES}")
  set(DIGIHYD_COMPONENTS ${folders})
  list(JOIN folders ", " DIGIHYD_COMPONENTS_TEXT)

  install(EXPORT digihydTargets NAMESPACE digihyd:: DESTINATION ${DIGIHYD_INSTALL_CMAKEDIR})
  configure_package_config_file(
    ${PROJECT_SOURCE_DIR}/cmake/digihydConfig.cmake.in
    ${PROJECT_BINARY_DIR}/digihydConfig.cmake
    INSTALL_DESTINATION ${DIGIHYD_INSTALL_CMAKEDIR}
    PATH_VARS DIGIHYD_INSTALL_DATADIR CMAKE_INSTALL_INCLUDEDIR)
  # 0.x: a minor version may change the API.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/digihydConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/digihydConfig.cmake
                ${PROJECT_BINARY_DIR}/digihydConfigVersion.cmake
          DESTINATION ${DIGIHYD_INSTALL_CMAKEDIR})

  install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${DIGIHYD_INSTALL_DATADIR}/configs)

  # The Debian packages that hold those CMake packages, for the .deb's Depends (the consumer of
  # the headers and static libraries needs them; the program's shared libraries are added by
  # dpkg-shlibdeps).
  set(debian_packages "")
  find_program(DPKG_QUERY dpkg-query)
  foreach(pkg IN LISTS packages)
    if(DPKG_QUERY AND ${pkg}_DIR)
      execute_process(COMMAND ${DPKG_QUERY} -S ${${pkg}_DIR} OUTPUT_VARIABLE owner
                      RESULT_VARIABLE status ERROR_QUIET)
      if(status EQUAL 0 AND owner MATCHES "^([^:, ]+)")
        list(APPEND debian_packages ${CMAKE_MATCH_1})
      endif()
    endif()
  endforeach()
  list(REMOVE_DUPLICATES debian_packages)
  list(JOIN debian_packages ", " DIGIHYD_DEB_DEPENDS)
  set(DIGIHYD_DEB_DEPENDS "${DIGIHYD_DEB_DEPENDS}" PARENT_SCOPE)
endfunction()

# `cpack -G DEB` in the build folder: digihyd_<version>_<arch>.deb installing under /usr.
macro(digihyd_package_deb)
  set(CPACK_PACKAGE_NAME digihyd)
  set(CPACK_PACKAGE_VENDOR digihyd)
  set(CPACK_PACKAGE_CONTACT "digihyd maintainers <digihyd@localhost>")
  set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
      "Simulator and controllers for digital-hydraulic engine valve actuators")
  set(CPACK_GENERATOR DEB)
  set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
  set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
  set(CPACK_DEBIAN_PACKAGE_SECTION science)
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "${DIGIHYD_DEB_DEPENDS}")
  set(CPACK_DEBIAN_PACKAGE_RECOMMENDS gnuplot-nox)
  include(CPack)
endmacro()
