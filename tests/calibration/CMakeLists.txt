svnav_add_test(calibration
  SOURCES test_chessboard.cpp test_calibration.cpp test_rectify.cpp test_ros_export.cpp
          test_capture.cpp synthetic_board.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS unit)
