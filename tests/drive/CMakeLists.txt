# drive module: protocol mapping, Perception, DriveSession/DriveLoop with the simulated boards,
# closed-loop runs in shipped worlds and decision quality against the simulator's ground truth.
set(_drive_libs svnav::sim)
set(_drive_defs "")
if(TARGET svnav_avrsim AND EXISTS ${PROJECT_SOURCE_DIR}/src/avrsim/firmware_in_loop.cpp)
  list(APPEND _drive_libs svnav_avrsim)
  set(_drive_defs SVNAV_HAVE_AVRSIM)
endif()
svnav_add_test(drive
  SOURCES test_drive.cpp test_closed_loop.cpp test_decision_quality.cpp
  LIBS ${_drive_libs}
  LABELS sim)
if(_drive_defs)
  target_compile_definitions(test_drive PRIVATE ${_drive_defs})
endif()
target_compile_definitions(test_drive PRIVATE
  SVNAV_DRIVE_WORLDS="${CMAKE_CURRENT_SOURCE_DIR}/worlds")

# Tuning tool for Perception's defaults (not a test; see tune_perception.cpp).
add_executable(tune_perception tune_perception.cpp)
target_link_libraries(tune_perception PRIVATE svnav::svnav ${_drive_libs})
target_compile_definitions(tune_perception PRIVATE
  SVNAV_DRIVE_WORLDS="${CMAKE_CURRENT_SOURCE_DIR}/worlds")
svnav_target_defaults(tune_perception)

# run_drive (drive_run.hpp): a whole run with its log, callbacks, stop flag and summary.
svnav_add_test(drive_run SOURCES test_drive_run.cpp LIBS svnav::sim nlohmann_json::nlohmann_json
               LABELS sim)

# Exploration: frontier goal selection and a whole exploration of a small room (simulated).
svnav_add_test(drive_explore SOURCES test_explore.cpp LIBS svnav::sim LABELS sim)
target_compile_definitions(test_drive_explore PRIVATE
  SVNAV_DRIVE_WORLDS="${CMAKE_CURRENT_SOURCE_DIR}/worlds")
