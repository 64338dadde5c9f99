# Smoke tests of the command-line tools: every app answers --help with exit code 0.
if(NOT SVNAV_BUILD_APPS)
  return()
endif()
foreach(app svnav-calibrate svnav-drive svnav-reconstruct svnav-bench)
  add_test(NAME "apps/${app} --help" COMMAND $<TARGET_FILE:${app}> --help)
  set_tests_properties("apps/${app} --help" PROPERTIES LABELS "apps;unit"
                       PASS_REGULAR_EXPRESSION "Usage:")
endforeach()
