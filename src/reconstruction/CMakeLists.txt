# svnav::reconstruction: per-frame point clouds from disparity maps, PCL filtering (Euclidean
# clusters, statistical outliers), voxel merge, PLY/PCD I/O, a rendered preview, and
# reconstruct_run (the whole offline reconstruction of a run directory). PCL is a
# PRIVATE dependency: include/svnav/reconstruction.hpp has no PCL types, so consumers need PCL
# only to link (svnavConfig.cmake finds it when this component was built).
find_package(PCL 1.10 QUIET COMPONENTS common io filters segmentation search kdtree)
if(NOT PCL_FOUND)
  message(STATUS "PCL not found: svnav::reconstruction and svnav-reconstruct are not built")
  return()
endif()

svnav_add_library(svnav_reconstruction STATIC EXPORT_NAME reconstruction SOURCES
  cloud_io.cpp
  cloud_reconstructor.cpp
  cloud_render.cpp
  pose_corrector.cpp
  reconstruct_run.cpp
  reconstruction_report.cpp
  run_summary.cpp
  topology_render.cpp)
# PCL's include directories as SYSTEM: its headers are not warning-clean under -Wpedantic.
target_include_directories(svnav_reconstruction SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(svnav_reconstruction PRIVATE ${PCL_DEFINITIONS})
if(SVNAV_SANITIZE)
  # Eigen turns EIGEN_MALLOC_ALREADY_ALIGNED off under AddressSanitizer and then frees aligned
  # vectors with its own header-offset scheme, while Debian's prebuilt PCL allocates them with
  # plain malloc (16-byte aligned, EIGEN_MAX_ALIGN_BYTES = 16): a PointCloud<Label> resized in
  # libpcl_segmentation and freed here is then a heap overflow. Match PCL's setting. Only this
  # target's sources include PCL headers.
  target_compile_definitions(svnav_reconstruction PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
# svnav::sim for the simulator's sonar mounts, which reconstruct_run uses on simulated runs.
target_link_libraries(svnav_reconstruction
  PUBLIC svnav::svnav
  PRIVATE svnav::sim nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
