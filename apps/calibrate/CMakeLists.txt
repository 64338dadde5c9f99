svnav_add_app(svnav-calibrate SOURCES main.cpp)
