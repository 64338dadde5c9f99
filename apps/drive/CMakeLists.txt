# svnav-drive: the closed loop (library: include/svnav/drive.hpp) for real, simulated and
# replayed runs.
svnav_add_app(svnav-drive SOURCES main.cpp modes.cpp output.cpp
              LIBS svnav::sim nlohmann_json::nlohmann_json ${OpenCV_LIBS})
# The live view (--serve) when svnav_live is built (cpp-httplib installed).
if(TARGET svnav_live)
  target_sources(svnav-drive PRIVATE serve.cpp)
  target_link_libraries(svnav-drive PRIVATE svnav_live)
  target_compile_definitions(svnav-drive PRIVATE SVNAV_HAVE_LIVE)
endif()
# Firmware in the loop (--firmware-sim) when the simavr harness is built with its backend.
if(TARGET svnav_avrsim AND EXISTS ${PROJECT_SOURCE_DIR}/src/avrsim/firmware_in_loop.cpp)
  target_link_libraries(svnav-drive PRIVATE svnav_avrsim)
  target_compile_definitions(svnav-drive PRIVATE SVNAV_HAVE_AVRSIM)
endif()
