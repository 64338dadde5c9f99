# live view (include/svnav/live_view.hpp): address, token and goal parsing, the snapshot store,
# and the server's request handling over real loopback sockets (bad paths and methods, bad JSON,
# oversized bodies, missing or wrong token, the client limit, slow clients).
if(TARGET svnav_live)
  svnav_add_test(live SOURCES test_live.cpp
                 LIBS svnav_live PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json ${OpenCV_LIBS}
                 LABELS unit)
endif()
