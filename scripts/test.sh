#!/usr/bin/env bash
# Install dependencies, build svnav and run the whole test suite.
#
#   scripts/test.sh                 Release build in build/, all tests
#   scripts/test.sh --sanitize      AddressSanitizer + UBSan build in build-asan/, all tests
#   scripts/test.sh -L unit         extra arguments go to ctest (here: only the unit label)
#
# Environment: BUILD_DIR overrides the build directory, JOBS the parallelism (default: nproc).
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=${BUILD_DIR:-build}
cmake_args=(-DCMAKE_BUILD_TYPE=Release)
ctest_args=()
for a in "$@"; do
  case "$a" in
    --sanitize) build_dir=${BUILD_DIR:-build-asan}; cmake_args+=(-DSVNAV_SANITIZE=ON) ;;
    *) ctest_args+=("$a") ;;
  esac
done
jobs=${JOBS:-$(nproc)}

scripts/install-deps.sh
cmake -S . -B "$build_dir" "${cmake_args[@]}"
cmake --build "$build_dir" --parallel "$jobs"
ctest --test-dir "$build_dir" --output-on-failure --parallel "$jobs" "${ctest_args[@]}"
