# matcher module: BlockMatcher (own SAD matcher + OpenCV BM/SGBM backends) and triangulation
# (horopter, Q reprojection). The SIMD kernels use Google Highway (Debian libhwy-dev) with
# run-time dispatch; hwy is a private dependency, so installed consumers must find it too.
find_package(hwy REQUIRED)
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/block_matcher.cpp
  ${CMAKE_CURRENT_LIST_DIR}/kernels.cpp
  ${CMAKE_CURRENT_LIST_DIR}/speckle.cpp
  ${CMAKE_CURRENT_LIST_DIR}/triangulation.cpp
  ${CMAKE_CURRENT_LIST_DIR}/worker_pool.cpp)
target_link_libraries(svnav PRIVATE hwy::hwy)
set_property(GLOBAL APPEND PROPERTY SVNAV_PACKAGE_DEPENDENCIES "find_dependency(hwy)")
