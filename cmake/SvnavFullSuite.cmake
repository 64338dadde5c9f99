# The full test suite, or an explicitly reduced one.
#
# Parts of the suite are built only when their tools are installed (avr-gcc: the firmware and its
# size checks; simavr + libelf: firmware-on-simulated-MCU and firmware-in-the-loop tests; PCL:
# svnav::reconstruction and its tests; clang with libFuzzer: the fuzz target; Python packages:
# the ROS camera_info and Open3D interop tests; opencv-doc: the real-image tests; chromium, node
# and the npm package playwright-core: the live view's browser test). With
# SVNAV_FULL_SUITE=ON (the default when the tests are built) a missing part stops the
# configuration with the list of what is missing and how to install it, so a suite that cannot
# run whole never passes by leaving tests out. -DSVNAV_FULL_SUITE=OFF (scripts/test.sh
# --reduced) builds what it can and prints what is left out; the list is also written to
# ${PROJECT_BINARY_DIR}/svnav-suite.txt.
#
# Missing tools can be faked for a test of this check (tests/suite): -DCMAKE_IGNORE_PATH=
# "/usr/bin;/bin;/usr/local/bin" hides avr-gcc, clang++ and python3 (find_program looks again
# for a command-line value of NOTFOUND, so that does not hide them),
# -DCMAKE_DISABLE_FIND_PACKAGE_PCL=ON hides PCL, -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON simavr.

# Whether clang++ links a libFuzzer target (clang without libclang-rt-14-dev does not). A
# success is cached; a failure is checked again at every configuration.
function(_svnav_libfuzzer_links out)
  set(${out} OFF PARENT_SCOPE)
  if(NOT SVNAV_CLANGXX)
    return()
  endif()
  if("${SVNAV_LIBFUZZER_LINKS_WITH}" STREQUAL "${SVNAV_CLANGXX}")
    set(${out} ON PARENT_SCOPE)
    return()
  endif()
  set(dir ${PROJECT_BINARY_DIR}/CMakeFiles/svnav_libfuzzer_check)
  file(MAKE_DIRECTORY ${dir})
  file(WRITE ${dir}/fuzz.cpp
       "#include <cstddef>\n#include <cstdint>\n"
       "extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${SVNAV_CLANGXX} -fsanitize=fuzzer ${dir}/fuzz.cpp -o ${dir}/fuzz
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(rc EQUAL 0)
    set(SVNAV_LIBFUZZER_LINKS_WITH ${SVNAV_CLANGXX} CACHE INTERNAL "clang++ that links libFuzzer")
    set(${out} ON PARENT_SCOPE)
  endif()
endfunction()

# Whether `python` imports `module`. A success is cached (importing open3d takes seconds); a
# failure is checked again at every configuration, so installing the package is noticed.
function(_svnav_python_imports out python module)
  set(${out} OFF PARENT_SCOPE)
  if(NOT python)
    return()
  endif()
  set(cached SVNAV_PYTHON_IMPORTS_${module})
  if(DEFINED ${cached} AND "${${cached}}" STREQUAL "${python}")
    set(${out} ON PARENT_SCOPE)
    return()
  endif()
  execute_process(COMMAND ${python} -c "import ${module}" RESULT_VARIABLE rc OUTPUT_QUIET
                  ERROR_QUIET)
  if(rc EQUAL 0)
    set(${cached} ${python} CACHE INTERNAL "${python} imports ${module}")
    set(${out} ON PARENT_SCOPE)
  endif()
endfunction()

# Checks every part of the suite after the targets are defined; see the top of this file.
function(svnav_check_full_suite)
  if(NOT SVNAV_BUILD_TESTS)
    return()
  endif()
  set(missing)
  if(NOT SVNAV_BUILD_FIRMWARE)
    if(SVNAV_AVR_GCC)
      list(APPEND missing "firmware ELFs and their size checks: SVNAV_BUILD_FIRMWARE is OFF")
    else()
      list(APPEND missing "firmware ELFs and their size checks: avr-gcc not found (apt install gcc-avr binutils-avr avr-libc arduino-core-avr)")
    endif()
  endif()
  if(NOT TARGET svnav_avrsim)
    list(APPEND missing "firmware on simulated ATmega328Ps and firmware-in-the-loop tests: simavr/libelf not found (apt install simavr libsimavr-dev libelf-dev)")
  endif()
  if(NOT TARGET svnav_reconstruction)
    list(APPEND missing "svnav::reconstruction, svnav-reconstruct and their tests: PCL not found (apt install libpcl-dev)")
  endif()
  if(NOT TARGET test_kernels_aarch64)
    list(APPEND missing "matcher kernels on aarch64 under qemu: cross toolchain, qemu-user or libhwy-dev:arm64 not found (apt install g++-aarch64-linux-gnu qemu-user; dpkg --add-architecture arm64 && apt-get update && apt install libhwy-dev:arm64)")
  endif()
  if(NOT SVNAV_BUILD_APPS)
    list(APPEND missing "command-line tool tests: SVNAV_BUILD_APPS is OFF")
  endif()
  if(NOT SVNAV_INSTALL)
    list(APPEND missing "install and find_package(svnav) consumer tests: SVNAV_INSTALL is OFF")
  endif()
  _svnav_libfuzzer_links(fuzzer_ok)
  if(NOT fuzzer_ok)
    list(APPEND missing "libFuzzer run of the frame decoder (a fixed-seed replay runs instead): clang++ with libFuzzer not found (apt install clang libclang-rt-14-dev)")
  endif()
  if(SVNAV_PYTHON3)
    set(python "${SVNAV_PYTHON3}")
  else()
    set(python "python3 (not found in /usr/bin)")
  endif()
  _svnav_python_imports(ros_ok "${SVNAV_PYTHON3}" camera_calibration_parsers)
  if(NOT ros_ok)
    list(APPEND missing "ROS camera_info read-back test: ${python} cannot import camera_calibration_parsers (apt install python3-camera-calibration-parsers)")
  endif()
  _svnav_python_imports(open3d_ok "${SVNAV_PYTHON3}" open3d)
  if(NOT open3d_ok)
    list(APPEND missing "Open3D PLY/PCD interop test: ${python} cannot import open3d (apt install python3-open3d)")
  endif()
  if(NOT TARGET svnav_live)
    list(APPEND missing "live view (svnav-drive --serve, svnav-view) and its tests: cpp-httplib not found (apt install libcpp-httplib-dev)")
  endif()
  get_property(browser_missing GLOBAL PROPERTY SVNAV_BROWSER_TEST_MISSING)
  if(browser_missing)
    list(APPEND missing "browser test of the live view: ${browser_missing}not found (apt install chromium nodejs, and scripts/install-deps.sh installs playwright-core with npm)")
  endif()
  if(NOT EXISTS "${SVNAV_OPENCV_DATA_DIR}/aloeL.jpg")
    list(APPEND missing "real-image tests (Aloe pair, chessboards): opencv-doc sample data not "
                        "found (apt install opencv-doc)")
  endif()

  set(report ${PROJECT_BINARY_DIR}/svnav-suite.txt)
  if(NOT missing)
    file(WRITE ${report} "svnav test suite: full\n")
    message(STATUS "svnav test suite: full (every part can be built)")
    return()
  endif()
  set(text "")
  foreach(m IN LISTS missing)
    string(APPEND text "  - ${m}\n")
  endforeach()
  if(SVNAV_FULL_SUITE)
    message(FATAL_ERROR
      "svnav: the full test suite cannot be built; missing:\n${text}"
      "Install them (scripts/install-deps.sh) or ask for a reduced suite explicitly: "
      "scripts/test.sh --reduced, or -DSVNAV_FULL_SUITE=OFF.")
  endif()
  file(WRITE ${report} "svnav test suite: REDUCED (SVNAV_FULL_SUITE=OFF); left out:\n${text}")
  message(WARNING "svnav: REDUCED test suite (SVNAV_FULL_SUITE=OFF); left out:\n${text}")
endfunction()
