# svnav-view: the live view's page over a recorded run directory, with a time slider.
# Built with svnav_live (cpp-httplib installed).
if(TARGET svnav_live)
  svnav_add_app(svnav-view SOURCES main.cpp LIBS svnav_live nlohmann_json::nlohmann_json
                ${OpenCV_LIBS})
endif()
