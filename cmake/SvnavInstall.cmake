# Install rules and the CMake package (find_package(svnav)):
#   svnav::svnav           core library
#   svnav::sim             simulated world (when built)
#   svnav::reconstruction  PCL-based reconstruction (when built; the config then finds PCL)
include(CMakePackageConfigHelpers)

set(SVNAV_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/svnav)
set(_svnav_export_targets svnav)
set(SVNAV_HAS_SIM OFF)
set(SVNAV_HAS_RECONSTRUCTION OFF)
if(TARGET svnav_sim)
  list(APPEND _svnav_export_targets svnav_sim)
  set(SVNAV_HAS_SIM ON)
endif()
if(TARGET svnav_reconstruction)
  list(APPEND _svnav_export_targets svnav_reconstruction)
  set(SVNAV_HAS_RECONSTRUCTION ON)
endif()

install(TARGETS ${_svnav_export_targets}
  EXPORT svnavTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/svnav DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/svnav/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/svnav)
if(EXISTS ${PROJECT_SOURCE_DIR}/data)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/svnav)
endif()

install(EXPORT svnavTargets
  NAMESPACE svnav::
  FILE svnavTargets.cmake
  DESTINATION ${SVNAV_CMAKE_INSTALL_DIR})

# Private link dependencies of the static libraries that consumers must find too; modules add
# lines with set_property(GLOBAL APPEND PROPERTY SVNAV_PACKAGE_DEPENDENCIES "find_dependency(x)").
get_property(_svnav_deps GLOBAL PROPERTY SVNAV_PACKAGE_DEPENDENCIES)
if(_svnav_deps)
  list(REMOVE_DUPLICATES _svnav_deps)
endif()
string(REPLACE ";" "\n" SVNAV_EXTRA_FIND_DEPENDENCIES "${_svnav_deps}")

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/svnavConfig.cmake.in
  ${PROJECT_BINARY_DIR}/svnavConfig.cmake
  INSTALL_DESTINATION ${SVNAV_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/svnavConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/svnavConfig.cmake ${PROJECT_BINARY_DIR}/svnavConfigVersion.cmake
        DESTINATION ${SVNAV_CMAKE_INSTALL_DIR})
