# Reconstruction tests. sim_run.cpp writes short simulated run directories as svnav-drive --sim
# does; make_sim_run exposes it to the command-line tests (tests/apps) and to manual runs.
if(NOT TARGET svnav::reconstruction)
  return()
endif()

add_library(svnav_test_simrun STATIC sim_run.cpp)
target_include_directories(svnav_test_simrun PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(svnav_test_simrun PUBLIC svnav::sim PRIVATE nlohmann_json::nlohmann_json)
svnav_target_defaults(svnav_test_simrun)

add_executable(make_sim_run make_sim_run.cpp)
target_link_libraries(make_sim_run PRIVATE svnav_test_simrun)
svnav_target_defaults(make_sim_run)

svnav_add_test(reconstruction SOURCES test_reconstruction.cpp
               LIBS svnav::reconstruction svnav_test_simrun LABELS unit sim)
svnav_add_test(reconstruct_run SOURCES test_reconstruct_run.cpp
               LIBS svnav::reconstruction svnav_test_simrun LABELS unit sim)
svnav_add_test(topology SOURCES test_topology.cpp
               LIBS svnav::reconstruction svnav_test_simrun LABELS unit sim)
