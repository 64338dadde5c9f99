# libsvnav: the core library (svnav::svnav). Each module lists its sources in
# <module>/module.cmake; optional components with heavier dependencies are separate targets:
#   sim/            svnav::sim             simulated world, stereo renderer, sensors, rover
#   reconstruction/ svnav::reconstruction  PCL-based cloud filtering and merging
#   avrsim/         (not exported)         simavr harness running the firmware ELFs
#   live/           (not exported)         live view: HTTP server and page (svnav-drive --serve)

svnav_add_library(svnav EXPORT_NAME svnav)
target_link_libraries(svnav
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads)

set(SVNAV_CORE_MODULES calibration matcher link segmenter navigation odometry runlog camera map2d
                       drive planning)
foreach(module ${SVNAV_CORE_MODULES})
  include(${CMAKE_CURRENT_SOURCE_DIR}/${module}/module.cmake)
endforeach()

# Firmware logic (PID, state machines, scheduling) compiled for the host: firmware/common/host.cmake
# defines SVNAV_FWLOGIC_SOURCES / SVNAV_FWLOGIC_INCLUDE_DIR for host tests and the simulator's
# rover model, which runs the same code as the boards.
if(EXISTS ${PROJECT_SOURCE_DIR}/firmware/common/host.cmake)
  include(${PROJECT_SOURCE_DIR}/firmware/common/host.cmake)
endif()

foreach(component sim reconstruction avrsim live)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
