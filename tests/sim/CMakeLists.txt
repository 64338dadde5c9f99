svnav_add_test(sim
  SOURCES test_world.cpp test_render.cpp test_sensors.cpp test_rover.cpp test_ground_truth.cpp
          test_chessboard.cpp test_simulated_boards.cpp test_matcher_truth.cpp
          test_render_real_camera.cpp
          test_world_generator.cpp
  LIBS svnav::sim
  LABELS sim)
