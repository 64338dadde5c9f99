# svnav-bench: developer benchmarks; one source file per subcommand.
svnav_add_app(svnav-bench SOURCES main.cpp stereo.cpp render.cpp pipeline.cpp map.cpp
              LIBS svnav::sim nlohmann_json::nlohmann_json)
