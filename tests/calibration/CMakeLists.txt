svnav_add_test(calibration
  SOURCES test_chessboard.cpp test_calibration.cpp test_rectify.cpp test_ros_export.cpp
          test_capture.cpp test_calibrate_app.cpp synthetic_board.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS unit)
if(TARGET svnav-calibrate)
  # The tool tests run the built svnav-calibrate.
  add_dependencies(test_calibration svnav-calibrate)
  target_compile_definitions(test_calibration PRIVATE
    SVNAV_CALIBRATE_EXE="$<TARGET_FILE:svnav-calibrate>")
endif()
if(TARGET svnav-calibrate AND TARGET svnav_sim)
  # Synthetic calibration: svnav-calibrate on chessboards rendered by the simulator.
  svnav_add_test(calibration_sim SOURCES test_synthetic_calibration.cpp
                 LIBS svnav::sim nlohmann_json::nlohmann_json LABELS sim)
  add_dependencies(test_calibration_sim svnav-calibrate)
  target_compile_definitions(test_calibration_sim PRIVATE
    SVNAV_CALIBRATE_EXE="$<TARGET_FILE:svnav-calibrate>")
endif()
