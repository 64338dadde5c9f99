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

# Closed-loop evaluation on generated worlds of the evaluation seed range, and the JSON line of
# svnav-bench closed-loop (run as a program when the apps are built).
svnav_add_test(closed_loop_eval
  SOURCES test_closed_loop_eval.cpp
  LIBS svnav::sim nlohmann_json::nlohmann_json
  LABELS sim)
if(TARGET svnav-bench)
  add_dependencies(test_closed_loop_eval svnav-bench)
  target_compile_definitions(test_closed_loop_eval PRIVATE
                             SVNAV_BENCH_EXE="$<TARGET_FILE:svnav-bench>")
endif()
