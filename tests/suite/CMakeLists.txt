# The full-suite rule (cmake/SvnavFullSuite.cmake): configuring svnav with every optional tool
# faked missing fails with the list of missing parts, unless a reduced suite is asked for, which
# then configures and lists what it leaves out. Two configurations of the whole project in a
# temporary directory (~10-20 s), no build.
add_test(NAME "suite/configure fails without a part of the full suite, reduced suite says what it leaves out"
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/configure
          -DGENERATOR=${CMAKE_GENERATOR} -DMAKE=${CMAKE_MAKE_PROGRAM}
          -DCXX=${CMAKE_CXX_COMPILER} -DCC=${CMAKE_C_COMPILER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_full_suite.cmake)
set_tests_properties(
  "suite/configure fails without a part of the full suite, reduced suite says what it leaves out"
  PROPERTIES LABELS "package;slow" TIMEOUT 300)
