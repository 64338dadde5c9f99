svnav_add_app(svnav-reconstruct SOURCES main.cpp)
