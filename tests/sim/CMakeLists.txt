svnav_add_test(sim
  SOURCES test_world.cpp test_render.cpp test_sensors.cpp test_rover.cpp test_ground_truth.cpp
          test_chessboard.cpp test_simulated_boards.cpp test_matcher_truth.cpp
          test_render_real_camera.cpp test_render_real_materials.cpp test_realism.cpp
          test_world_generator.cpp
  LIBS svnav::sim
  LABELS sim)

# Contrast of real photographs and rendered materials (docs/simulation.md, "Real materials").
add_executable(sim_texture_stats texture_stats.cpp)
target_link_libraries(sim_texture_stats PRIVATE svnav::sim)
svnav_target_defaults(sim_texture_stats)
