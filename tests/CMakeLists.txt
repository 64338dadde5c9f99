# Test suite. Catch2 2.13 test cases are registered one by one with catch_discover_tests, so
# `ctest -N` lists them and labels select subsets:
#   unit      fast library tests             sim       simulator and closed-loop runs
#   firmware  firmware ELFs on simavr        package   install + find_package consumers
#   apps      command-line tools             slow      anything above a few seconds
# e.g. `ctest -L unit`, `ctest -LE slow`.
find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(svnav_catch_main STATIC catch_main.cpp)
target_link_libraries(svnav_catch_main PUBLIC Catch2::Catch2)
svnav_target_defaults(svnav_catch_main)

# Real test images Debian's opencv-doc ships (chessboard pairs, Aloe with ground truth).
find_path(SVNAV_OPENCV_DATA_DIR NAMES aloeL.jpg left01.jpg
          PATHS /usr/share/doc/opencv-doc/examples/data /usr/share/opencv4/samples/data
          NO_DEFAULT_PATH)
if(NOT SVNAV_OPENCV_DATA_DIR)
  # The full-suite check (cmake/SvnavFullSuite.cmake) stops here unless SVNAV_FULL_SUITE=OFF.
  message(WARNING "opencv-doc sample data not found: tests that use it will fail. "
                  "Run scripts/install-deps.sh.")
  set(SVNAV_OPENCV_DATA_DIR "/usr/share/doc/opencv-doc/examples/data")
endif()
# SVNAV_FULL_SUITE=1 in the tests: a test that cannot run for a missing tool fails instead of
# passing with a warning (the reduced suite, SVNAV_FULL_SUITE=OFF, lets it skip).
if(SVNAV_FULL_SUITE)
  set(_svnav_full_suite 1)
else()
  set(_svnav_full_suite 0)
endif()

# svnav_add_test(<name> SOURCES ... [LIBS ...] [LABELS ...])
# One executable per module. Test cases tagged [slow] get the extra label "slow".
function(svnav_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  set(exe test_${name})
  add_executable(${exe} ${T_SOURCES})
  target_link_libraries(${exe} PRIVATE svnav_catch_main svnav::svnav ${T_LIBS})
  target_compile_definitions(${exe} PRIVATE
    SVNAV_OPENCV_DATA_DIR="${SVNAV_OPENCV_DATA_DIR}"
    SVNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SVNAV_BINARY_DIR="${PROJECT_BINARY_DIR}"
    SVNAV_PYTHON3="${SVNAV_PYTHON3}"
    SVNAV_FULL_SUITE=${_svnav_full_suite})
  svnav_target_defaults(${exe})
  catch_discover_tests(${exe} TEST_SPEC "~[slow]" TEST_PREFIX "${name}/" TEST_LIST ${exe}_fast
                       PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  catch_discover_tests(${exe} TEST_SPEC "[slow]" TEST_PREFIX "${name}/" TEST_LIST ${exe}_slow
                       PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # Catch's discovery script writes PROPERTIES unquoted, so a list-valued LABELS would keep only
  # its first element. Labels are set instead by a CTest include file that runs after Catch's.
  set(label_file ${CMAKE_CURRENT_BINARY_DIR}/${exe}_labels.cmake)
  file(WRITE ${label_file}
    "foreach(t IN LISTS ${exe}_fast)\n"
    "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${T_LABELS}\")\n"
    "endforeach()\n"
    "foreach(t IN LISTS ${exe}_slow)\n"
    "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${T_LABELS};slow\")\n"
    "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
endfunction()

file(GLOB _svnav_test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _svnav_test_dirs)
foreach(dir ${_svnav_test_dirs})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
