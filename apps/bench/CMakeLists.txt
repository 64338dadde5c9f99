# svnav-bench: developer benchmarks; one source file per subcommand.
set(_svnav_bench_libs svnav::sim nlohmann_json::nlohmann_json)
if(TARGET svnav::reconstruction)
  list(APPEND _svnav_bench_libs svnav::reconstruction)
endif()
svnav_add_app(svnav-bench SOURCES main.cpp stereo.cpp render.cpp pipeline.cpp map.cpp worlds.cpp
              closed_loop.cpp
              LIBS ${_svnav_bench_libs})
if(TARGET svnav::reconstruction)
  target_compile_definitions(svnav-bench PRIVATE SVNAV_BENCH_HAS_RECONSTRUCTION)
endif()
