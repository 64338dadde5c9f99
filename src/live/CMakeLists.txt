# svnav_live (include/svnav/live_view.hpp): the live view's HTTP server, snapshot store and page.
# cpp-httplib from Debian (libcpp-httplib-dev: a compiled library with pkg-config flags, which
# must be used as given: they select the library's build options). Not exported: svnav-drive and
# svnav-view link it.
# Without it there is no svnav_live: svnav-drive answers --serve with "not implemented", svnav-view
# and the live tests are not built, and the full suite (cmake/SvnavFullSuite.cmake) says so.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(CPPHTTPLIB QUIET IMPORTED_TARGET GLOBAL cpp-httplib>=0.11)
endif()
if(NOT CPPHTTPLIB_FOUND)
  message(STATUS "svnav: cpp-httplib not found: no live view (apt install libcpp-httplib-dev)")
  return()
endif()

set(assets ${CMAKE_CURRENT_SOURCE_DIR}/assets/index.html ${CMAKE_CURRENT_SOURCE_DIR}/assets/app.js
           ${CMAKE_CURRENT_SOURCE_DIR}/assets/style.css)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/live_assets.cpp)
add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -DASSET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/assets -DOUT=${generated} -P
          ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${assets} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the live view page")

add_library(svnav_live STATIC common.cpp store.cpp render.cpp server.cpp ${generated})
target_include_directories(svnav_live PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(svnav_live PUBLIC svnav::svnav PRIVATE PkgConfig::CPPHTTPLIB
                                                             nlohmann_json::nlohmann_json Threads::Threads)
svnav_target_defaults(svnav_live)
