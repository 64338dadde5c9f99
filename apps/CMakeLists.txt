# Thin command-line tools composed from the library modules. Each app owns its folder; shared
# app-only helpers (error reporting, argument helpers) live in common/.
find_package(CLI11 2 REQUIRED)

add_library(svnav_appcommon STATIC common/app.cpp)
target_include_directories(svnav_appcommon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(svnav_appcommon PUBLIC svnav::svnav CLI11::CLI11)
svnav_target_defaults(svnav_appcommon)

# svnav_add_app(<name> SOURCES ... [LIBS ...])
function(svnav_add_app name)
  cmake_parse_arguments(APP "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${APP_SOURCES})
  target_link_libraries(${name} PRIVATE svnav_appcommon ${APP_LIBS})
  svnav_target_defaults(${name})
  if(SVNAV_INSTALL)
    install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endfunction()

foreach(app calibrate drive reconstruct bench view)
  add_subdirectory(${app})
endforeach()
