# Smoke tests of the command-line tools: every app answers --help with exit code 0.
if(NOT SVNAV_BUILD_APPS)
  return()
endif()
foreach(app svnav-calibrate svnav-drive svnav-reconstruct svnav-bench)
  add_test(NAME "apps/${app} --help" COMMAND $<TARGET_FILE:${app}> --help)
  set_tests_properties("apps/${app} --help" PROPERTIES LABELS "apps;unit"
                       PASS_REGULAR_EXPRESSION "Usage:")
endforeach()

# svnav-drive end to end: a dry run with log, annotation and summary; bad arguments; SIGINT
# (STOP sent, log closed cleanly); replay of recorded image sequences.
foreach(case dry_run_log bad_args sigint replay)
  add_test(NAME "apps/svnav-drive ${case}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/drive_app_test.py
                   $<TARGET_FILE:svnav-drive> ${PROJECT_SOURCE_DIR}/tests/runlog/svlog_reader.py
                   ${CMAKE_CURRENT_BINARY_DIR}/drive_${case} ${case})
  set_tests_properties("apps/svnav-drive ${case}" PROPERTIES LABELS "apps;sim"
                       PASS_REGULAR_EXPRESSION "^ok ${case}" TIMEOUT 300)
endforeach()
