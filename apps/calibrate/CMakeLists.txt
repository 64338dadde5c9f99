# highgui only for the optional --show window of the live mode.
find_package(OpenCV 4 REQUIRED COMPONENTS highgui)
svnav_add_app(svnav-calibrate SOURCES main.cpp live.cpp calibrate_io.cpp LIBS opencv_highgui)
