# Installs the build into a temporary prefix and builds examples/ against it with
# find_package(svnav), then runs the examples' self-checks.
if(NOT SVNAV_INSTALL)
  return()
endif()
add_test(NAME "package/install and build examples with find_package(svnav)"
  COMMAND ${CMAKE_COMMAND}
    -DSVNAV_BUILD_DIR=${PROJECT_BINARY_DIR}
    -DEXAMPLES_DIR=${PROJECT_SOURCE_DIR}/examples
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -DSANITIZE=${SVNAV_SANITIZE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consume.cmake)
set_tests_properties("package/install and build examples with find_package(svnav)"
  PROPERTIES LABELS "package;slow" TIMEOUT 900)
