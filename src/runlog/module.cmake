# runlog module (include/svnav/runlog.hpp): run directory, record file writer and reader.
# zlib (CRC-32) and libpng (fast lossless images) are private dependencies; consumers of the
# static library find them again through svnavConfig.cmake.
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/manifest.cpp
  ${CMAKE_CURRENT_LIST_DIR}/png_codec.cpp
  ${CMAKE_CURRENT_LIST_DIR}/reader.cpp
  ${CMAKE_CURRENT_LIST_DIR}/record_format.cpp
  ${CMAKE_CURRENT_LIST_DIR}/writer.cpp)
target_link_libraries(svnav PRIVATE ZLIB::ZLIB PNG::PNG)
set_property(GLOBAL APPEND PROPERTY SVNAV_PACKAGE_DEPENDENCIES "find_dependency(ZLIB)")
set_property(GLOBAL APPEND PROPERTY SVNAV_PACKAGE_DEPENDENCIES "find_dependency(PNG)")
