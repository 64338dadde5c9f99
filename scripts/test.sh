#!/usr/bin/env bash
# Install dependencies, build svnav and run the whole test suite.
#
#   scripts/test.sh                 Release build in build/, the full suite
#   scripts/test.sh --sanitize      AddressSanitizer + UBSan build in build-asan/, the full suite
#   scripts/test.sh --reduced       build and run what the installed tools allow, without
#                                   installing anything, and say what is left out
#   scripts/test.sh -L unit         extra arguments go to ctest (here: only the unit label)
#
# The full suite (the default) fails at the configure step when a part of it cannot be built
# (no avr-gcc, simavr, PCL, clang/libFuzzer, ROS or Open3D Python packages, opencv-doc data):
# a missing tool never makes tests vanish silently. --reduced (CMake -DSVNAV_FULL_SUITE=OFF)
# is the explicit way to run less; the list of what it leaves out is printed at the end.
#
# Environment: BUILD_DIR overrides the build directory, JOBS the parallelism (default: nproc).
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=${BUILD_DIR:-build}
cmake_args=(-DCMAKE_BUILD_TYPE=Release)
ctest_args=()
full_suite=ON
for a in "$@"; do
  case "$a" in
    --sanitize) build_dir=${BUILD_DIR:-build-asan}; cmake_args+=(-DSVNAV_SANITIZE=ON) ;;
    --reduced) full_suite=OFF ;;
    *) ctest_args+=("$a") ;;
  esac
done
# Always passed: a build directory configured once with --reduced must not stay reduced.
cmake_args+=(-DSVNAV_FULL_SUITE=$full_suite)
jobs=${JOBS:-$(nproc)}

if [[ $full_suite == ON ]]; then
  scripts/install-deps.sh
else
  echo "test.sh: reduced suite: not installing dependencies (scripts/install-deps.sh)"
fi
cmake -S . -B "$build_dir" "${cmake_args[@]}"
cmake --build "$build_dir" --parallel "$jobs"
status=0
ctest --test-dir "$build_dir" --output-on-failure --parallel "$jobs" "${ctest_args[@]}" || status=$?
if [[ $full_suite == OFF ]]; then
  echo
  cat "$build_dir/svnav-suite.txt" 2>/dev/null || true
fi
exit $status
