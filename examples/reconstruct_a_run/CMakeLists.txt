# Needs the PCL-based component: find_package(svnav) provides svnav::reconstruction when the
# installed svnav was built with PCL.
if(TARGET svnav::reconstruction)
  add_executable(reconstruct_a_run main.cpp)
  target_link_libraries(reconstruct_a_run PRIVATE svnav::reconstruction)
else()
  message(STATUS "svnav was built without PCL (no svnav::reconstruction): reconstruct_a_run skipped")
endif()
