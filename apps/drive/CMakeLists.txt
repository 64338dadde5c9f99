svnav_add_app(svnav-drive SOURCES main.cpp)
