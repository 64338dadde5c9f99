# svnav-reconstruct: 3D cloud and 2D sonar map from a run directory. Needs svnav::reconstruction
# (PCL); without it the tool only says so.
if(TARGET svnav::reconstruction)
  svnav_add_app(svnav-reconstruct SOURCES main.cpp run_input.cpp
                LIBS svnav::reconstruction svnav::sim nlohmann_json::nlohmann_json)
else()
  svnav_add_app(svnav-reconstruct SOURCES unavailable.cpp)
endif()
