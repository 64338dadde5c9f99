# Smoke tests of the command-line tools: every app answers --help with exit code 0.
if(NOT SVNAV_BUILD_APPS)
  return()
endif()
foreach(app svnav-calibrate svnav-drive svnav-reconstruct svnav-bench)
  add_test(NAME "apps/${app} --help" COMMAND $<TARGET_FILE:${app}> --help)
  set_tests_properties("apps/${app} --help" PROPERTIES LABELS "apps;unit"
                       PASS_REGULAR_EXPRESSION "Usage:")
endforeach()

# svnav-reconstruct and svnav-bench map on a short simulated run written by make_sim_run
# (tests/reconstruction): outputs, report, scores against the ground truth, Open3D/PCL interop,
# map_server keys, errors, truncated logs, Ctrl-C, and byte-identical maps and clouds against
# the golden checksums of reconstruct_golden.json.
if(TARGET svnav::reconstruction)
  set(_recon_tools --reconstruct $<TARGET_FILE:svnav-reconstruct> --bench $<TARGET_FILE:svnav-bench>
                   --make-run $<TARGET_FILE:make_sim_run> --work ${CMAKE_CURRENT_BINARY_DIR}/reconstruct)
  set(_recon_script ${CMAKE_CURRENT_SOURCE_DIR}/reconstruct_cli.py)
  foreach(case make-run reconstruct score interop map-yaml errors truncated interrupt golden)
    set(name "apps/svnav-reconstruct ${case}")
    add_test(NAME "${name}" COMMAND /usr/bin/python3 ${_recon_script} ${case} ${_recon_tools})
    set_tests_properties("${name}" PROPERTIES LABELS "apps;sim" TIMEOUT 300)
    if(case STREQUAL "make-run")
      set_tests_properties("${name}" PROPERTIES FIXTURES_SETUP svnav_recon_run)
    elseif(case STREQUAL "reconstruct")
      set_tests_properties("${name}" PROPERTIES FIXTURES_SETUP svnav_recon_out
                                                FIXTURES_REQUIRED svnav_recon_run)
    elseif(case MATCHES "score|interop|map-yaml")
      set_tests_properties("${name}" PROPERTIES FIXTURES_REQUIRED "svnav_recon_run;svnav_recon_out")
    else()
      set_tests_properties("${name}" PROPERTIES FIXTURES_REQUIRED svnav_recon_run)
    endif()
  endforeach()
  set_tests_properties("apps/svnav-reconstruct interop" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
  # The accuracy targets (3D median <= 2 cm, fused 2D IoU >= 0.8) on a 90 s fixture run and on
  # the demo's four-minute svnav-drive office run, with the tools' defaults.
  foreach(case target-wander target-drive)
    set(name "apps/svnav-reconstruct ${case}")
    add_test(NAME "${name}" COMMAND /usr/bin/python3 ${_recon_script} ${case} ${_recon_tools}
                                    --drive $<TARGET_FILE:svnav-drive>)
    set_tests_properties("${name}" PROPERTIES LABELS "apps;sim" TIMEOUT 900)
  endforeach()
endif()

# svnav-drive end to end: a dry run with log, annotation and summary; bad arguments; SIGINT
# (STOP sent, log closed cleanly); replay of recorded image sequences.
foreach(case dry_run_log bad_args sigint replay goal goal_name goal_unreachable goal_in_wall)
  add_test(NAME "apps/svnav-drive ${case}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/drive_app_test.py
                   $<TARGET_FILE:svnav-drive> ${PROJECT_SOURCE_DIR}/tests/runlog/svlog_reader.py
                   ${CMAKE_CURRENT_BINARY_DIR}/drive_${case} ${case})
  set_tests_properties("apps/svnav-drive ${case}" PROPERTIES LABELS "apps;sim"
                       PASS_REGULAR_EXPRESSION "^ok ${case}" TIMEOUT 300)
endforeach()
# The closet's unreachable proof drives up to 120 simulated seconds (about 40 until the proof).
set_tests_properties("apps/svnav-drive goal_unreachable" PROPERTIES TIMEOUT 900)
