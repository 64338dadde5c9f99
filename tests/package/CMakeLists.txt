# Installs the build into a temporary prefix, builds examples/ against it with
# find_package(svnav) as a standalone project, and runs the examples on real data: the Aloe
# pair and the chessboard pairs of Debian's opencv-doc, a rig calibrated by the installed
# svnav-calibrate, run logs written by make_example_data, a simulated run written by
# make_sim_run (with PCL), and (with simavr) the real firmwares on simulated boards behind
# pseudo-terminals (firmware_loop).
if(NOT SVNAV_INSTALL)
  return()
endif()
add_executable(make_example_data make_example_data.cpp)
target_link_libraries(make_example_data PRIVATE svnav::svnav)
svnav_target_defaults(make_example_data)

set(_firmware_loop)
if(TARGET svnav_avrsim)
  add_executable(firmware_loop firmware_loop.cpp)
  target_link_libraries(firmware_loop PRIVATE svnav_avrsim)
  svnav_target_defaults(firmware_loop)
  set(_firmware_loop -DFIRMWARE_LOOP=$<TARGET_FILE:firmware_loop>)
endif()

# reconstruct_a_run runs on a simulated run written by make_sim_run (tests/reconstruction).
set(_make_sim_run)
if(TARGET svnav::reconstruction)
  set(_make_sim_run -DMAKE_SIM_RUN=$<TARGET_FILE:make_sim_run>)
endif()

add_test(NAME "package/install and build examples with find_package(svnav)"
  COMMAND ${CMAKE_COMMAND}
    -DSVNAV_BUILD_DIR=${PROJECT_BINARY_DIR}
    -DEXAMPLES_DIR=${PROJECT_SOURCE_DIR}/examples
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -DSANITIZE=${SVNAV_SANITIZE}
    -DDATA_DIR=${SVNAV_OPENCV_DATA_DIR}
    -DMAKE_EXAMPLE_DATA=$<TARGET_FILE:make_example_data>
    ${_firmware_loop}
    ${_make_sim_run}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consume.cmake)
set_tests_properties("package/install and build examples with find_package(svnav)"
  PROPERTIES LABELS "package;slow" TIMEOUT 900)
