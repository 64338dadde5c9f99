# svnav-reconstruct: 3D cloud and 2D sonar map from a run directory. Needs svnav::reconstruction
# (PCL); without it the tool only says so.
if(TARGET svnav::reconstruction)
  svnav_add_app(svnav-reconstruct SOURCES main.cpp LIBS svnav::reconstruction)
else()
  svnav_add_app(svnav-reconstruct SOURCES unavailable.cpp)
endif()
