# cmake -DSOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=... -DMAKE=... -DCXX=... -DCC=... -P check_full_suite.cmake
foreach(v SOURCE_DIR WORK_DIR GENERATOR MAKE CXX CC)
  if(NOT ${v})
    message(FATAL_ERROR "check_full_suite.cmake: ${v} is not set")
  endif()
endforeach()

# Every optional part faked missing (the hooks are listed in cmake/SvnavFullSuite.cmake).
set(missing_tools
  "-DCMAKE_IGNORE_PATH=/usr/bin\;/bin\;/usr/local/bin"
  -DCMAKE_DISABLE_FIND_PACKAGE_PCL=ON -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON)
# What the message must name for each.
set(expected "avr-gcc not found" "simavr/libelf not found" "PCL not found"
             "clang\\+\\+ with libFuzzer not found" "cannot import camera_calibration_parsers"
             "cannot import open3d")

function(configure name out_rc out_text)
  set(dir ${WORK_DIR}/${name})
  file(REMOVE_RECURSE ${dir})
  execute_process(
    COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${dir} -G ${GENERATOR} -DCMAKE_MAKE_PROGRAM=${MAKE}
            -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_C_COMPILER=${CC} -DCMAKE_BUILD_TYPE=Release
            ${missing_tools} ${ARGN}
    RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
  set(${out_rc} ${rc} PARENT_SCOPE)
  set(${out_text} "${o}${e}" PARENT_SCOPE)
endfunction()

function(expect_all text what)
  foreach(x IN LISTS expected)
    if(NOT text MATCHES "${x}")
      message(FATAL_ERROR "${what}: the output does not name '${x}':\n${text}")
    endif()
  endforeach()
endfunction()

# 1. The default (full suite): configuration fails and names every missing part.
configure(full rc text)
if(rc EQUAL 0)
  message(FATAL_ERROR "configuring with the tools missing succeeded; it must fail:\n${text}")
endif()
if(NOT text MATCHES "the full test suite cannot be built" OR NOT text MATCHES "--reduced")
  message(FATAL_ERROR "the failure does not say the full suite cannot be built:\n${text}")
endif()
expect_all("${text}" "full suite")
message(STATUS "full suite without the tools: configuration fails as it must")

# 2. A reduced suite asked for explicitly: configuration succeeds and says what it leaves out.
configure(reduced rc text -DSVNAV_FULL_SUITE=OFF)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the reduced suite did not configure:\n${text}")
endif()
if(NOT text MATCHES "REDUCED test suite")
  message(FATAL_ERROR "the reduced suite does not say it is reduced:\n${text}")
endif()
expect_all("${text}" "reduced suite")
file(READ ${WORK_DIR}/reduced/svnav-suite.txt report)
expect_all("${report}" "svnav-suite.txt")
message(STATUS "reduced suite: configures and lists what it leaves out")
file(REMOVE_RECURSE ${WORK_DIR})
