# svnav::sim: simulated indoor world (worlds, stereo renderer with ground truth, sensors, rover
# physics, simulated StereoSource). A separate static library so robot code that links only
# svnav::svnav does not carry it.
file(GLOB SVNAV_WORLD_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/worlds/*.yaml)
set(_svnav_builtin_worlds ${CMAKE_CURRENT_BINARY_DIR}/builtin_worlds.cpp)
add_custom_command(
  OUTPUT ${_svnav_builtin_worlds}
  COMMAND ${CMAKE_COMMAND} -DWORLD_DIR=${PROJECT_SOURCE_DIR}/data/worlds
          -DOUT=${_svnav_builtin_worlds} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  DEPENDS ${SVNAV_WORLD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_worlds.cmake
  COMMENT "Embedding the simulated worlds of data/worlds"
  VERBATIM)

svnav_add_library(svnav_sim STATIC EXPORT_NAME sim SOURCES
  calibrated_rig.cpp
  camera_model.cpp
  lens.cpp
  map_score.cpp
  chessboard.cpp
  closed_loop.cpp
  ground_truth.cpp
  params.cpp
  realism.cpp
  renderer.cpp
  scene.cpp
  simulated_boards.cpp
  simulator.cpp
  stereo_source.cpp
  surfaces.cpp
  texture.cpp
  world.cpp
  world_generator.cpp
  ${_svnav_builtin_worlds})
target_link_libraries(svnav_sim PUBLIC svnav::svnav)
# The host-side board model (SimulatedBoards) runs the boards' own portable logic, compiled in
# here; its headers stay private (robot_backend.hpp does not expose them).
if(NOT SVNAV_FWLOGIC_SOURCES)
  message(FATAL_ERROR "svnav_sim needs the firmware logic (firmware/common/host.cmake)")
endif()
target_sources(svnav_sim PRIVATE ${SVNAV_FWLOGIC_SOURCES})
target_include_directories(svnav_sim PRIVATE ${SVNAV_FWLOGIC_INCLUDE_DIR})
