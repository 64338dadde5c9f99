# svnav examples: small programs that use the installed library through find_package(svnav).
# Build them against an install prefix:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/path/to/prefix && cmake --build build-examples
# The test suite does exactly this (tests/package) and runs each example's self-check.
cmake_minimum_required(VERSION 3.16...3.25)
project(svnav_examples LANGUAGES CXX)

find_package(svnav 0.1 REQUIRED)
enable_testing()

add_subdirectory(rig_depth)
