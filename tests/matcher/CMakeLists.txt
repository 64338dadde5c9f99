svnav_add_test(matcher SOURCES test_matcher.cpp test_matcher_reference.cpp test_triangulation.cpp LABELS unit)

# svnav-bench stereo / reproject: one JSON line with the documented keys; clear errors.
if(TARGET svnav-bench)
  set(_bench $<TARGET_FILE:svnav-bench>)
  set(_aloe --left ${SVNAV_OPENCV_DATA_DIR}/aloeL.jpg --right ${SVNAV_OPENCV_DATA_DIR}/aloeR.jpg)
  set(_number "-?[0-9][0-9.]*")  # no groups: CMake regexes allow at most nine
  add_test(NAME "matcher/svnav-bench stereo prints one JSON line"
           COMMAND ${_bench} stereo ${_aloe} --gt ${SVNAV_OPENCV_DATA_DIR}/aloeGT.png --scale 0.25
                   --num-disparities 48 --repeat 2 --sgbm)
  set_tests_properties("matcher/svnav-bench stereo prints one JSON line" PROPERTIES
    LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^{\"width\":321,\"height\":278,\"num_disparities\":48,\"window\":9,\"threads\":1,\"repeat\":2,\"simd\":\"[A-Z0-9_]+\",\"svnav_ms\":${_number},\"opencv_bm_ms\":${_number},\"speed_ratio\":${_number},\"svnav_cpu_ms\":${_number},\"opencv_bm_cpu_ms\":${_number},\"cpu_speed_ratio\":${_number},\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number},\"opencv_bm\":{\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number}},\"opencv_sgbm\":{\"ms\":${_number},\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number}}}\n$")
  add_test(NAME "matcher/svnav-bench reproject prints one JSON line"
           COMMAND ${_bench} reproject ${_aloe} --resize 160x120 --num-disparities 16 --repeat 2)
  set_tests_properties("matcher/svnav-bench reproject prints one JSON line" PROPERTIES
    LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^{\"width\":160,\"height\":120,\"points\":[0-9]+,\"colour\":\"no\",\"repeat\":2,\"svnav_ms\":${_number},\"opencv_ms\":${_number},\"opencv_int16_ms\":${_number},\"opencv_float_ms\":${_number},\"speed_ratio\":${_number},\"max_rel_error\":0\\.00000[0-9]+}\n$")
  foreach(bad
      "missing image|stereo --left nowhere.png --right nowhere.png|cannot read image 'nowhere.png'"
      "bad resize|stereo;${_aloe};--resize;640by480|--resize must look like 640x480"
      "bad window|stereo;${_aloe};--window;4|MatcherParams.window must be odd"
      "ground truth of another size|stereo;${_aloe};--gt;${SVNAV_OPENCV_DATA_DIR}/left01.jpg|must have the images' size")
    string(REPLACE "|" ";" parts "${bad}")
    list(GET parts 0 what)
    list(GET parts 1 args)
    list(GET parts 2 message)
    string(REPLACE " " ";" args "${args}")
    add_test(NAME "matcher/svnav-bench rejects ${what}" COMMAND ${_bench} ${args})
    set_tests_properties("matcher/svnav-bench rejects ${what}" PROPERTIES
      LABELS "apps;unit" PASS_REGULAR_EXPRESSION "${message}")
  endforeach()
endif()
