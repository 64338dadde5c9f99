# svnav-view: the live view's page over a recorded run directory, with a time slider.
svnav_add_app(svnav-view SOURCES main.cpp LIBS svnav_live nlohmann_json::nlohmann_json ${OpenCV_LIBS})
