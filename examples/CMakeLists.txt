# svnav examples: small programs that use the installed library through find_package(svnav).
# This folder is a standalone CMake project, the way your own robot's code would be. Build it
# against an install prefix:
#   cmake --install build --prefix /tmp/svnav-prefix
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/tmp/svnav-prefix
#   cmake --build build-examples
# See README.md here for what each program does and its command line. The test suite does
# exactly this (tests/package/consume.cmake) and runs the examples on real images and logs.
cmake_minimum_required(VERSION 3.16...3.25)
# C as well as C++: svnav::reconstruction links PCL, whose Debian build pulls in VTK, and VTK's
# MPI module needs find_package(MPI) for C (MPI::MPI_C), which works only with C enabled.
project(svnav_examples LANGUAGES C CXX)

find_package(svnav 0.1 REQUIRED)
enable_testing()

add_subdirectory(rig_depth)
add_subdirectory(disparity_from_two_images)
add_subdirectory(obstacle_decision_from_a_pair)
add_subdirectory(read_run_log)
add_subdirectory(drive_a_robot_link)
add_subdirectory(quickstart)
add_subdirectory(reconstruct_a_run)
