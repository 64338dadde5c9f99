# link module tests (label unit): protocol.h, the frame decoder, streams, RobotLink against the
# real board logic, and a short fixed-seed fuzz run of the frame decoder.
svnav_add_test(link
  SOURCES test_protocol.cpp test_frame_stream.cpp test_streams.cpp test_robot_link.cpp
          ${SVNAV_FWLOGIC_SOURCES}
  LABELS unit)
target_include_directories(test_link PRIVATE ${SVNAV_FWLOGIC_INCLUDE_DIR})

# libFuzzer target, built with clang++ when it is installed (libclang-rt-14-dev provides the
# fuzzer runtime); the suite runs it for a fixed seed and a fixed number of inputs. Without
# clang a standalone driver replays fixed-seed random inputs through the same entry point.
set(_fuzz_sources ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_frame_decoder.cpp
                  ${PROJECT_SOURCE_DIR}/src/link/frame_stream.cpp)
find_program(SVNAV_CLANGXX NAMES clang++ clang++-14)
if(SVNAV_CLANGXX)
  set(_fuzz_exe ${CMAKE_CURRENT_BINARY_DIR}/fuzz_frame_decoder)
  add_custom_command(OUTPUT ${_fuzz_exe}
    COMMAND ${SVNAV_CLANGXX} -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined
            -fno-sanitize-recover=undefined -I${PROJECT_SOURCE_DIR}/include
            ${_fuzz_sources} -o ${_fuzz_exe}
    DEPENDS ${_fuzz_sources} ${PROJECT_SOURCE_DIR}/include/svnav/link.hpp
            ${PROJECT_SOURCE_DIR}/include/svnav/protocol.h
    COMMENT "Building libFuzzer target fuzz_frame_decoder with clang++"
    VERBATIM)
  add_custom_target(fuzz_frame_decoder ALL DEPENDS ${_fuzz_exe})
  # Seeds (valid frames, noise, a damaged frame) are read, never written: no corpus directory,
  # so every run does the same 50000 inputs (~4 s). For a long campaign run the binary by hand with a
  # corpus directory, e.g. build/tests/link/fuzz_frame_decoder -max_total_time=600 corpus/.
  file(GLOB _fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_seeds/*)
  string(REPLACE ";" "," _fuzz_seed_list "${_fuzz_seeds}")
  add_test(NAME "link/fuzz frame decoder with libFuzzer, fixed seed"
    COMMAND ${_fuzz_exe} -seed=1 -runs=50000 -max_len=1024 -print_final_stats=1
            -seed_inputs=${_fuzz_seed_list})
else()
  add_executable(fuzz_frame_decoder ${_fuzz_sources})
  target_compile_definitions(fuzz_frame_decoder PRIVATE SVNAV_FUZZ_STANDALONE)
  target_include_directories(fuzz_frame_decoder PRIVATE ${PROJECT_SOURCE_DIR}/include)
  svnav_target_defaults(fuzz_frame_decoder)
  add_test(NAME "link/fuzz frame decoder with libFuzzer, fixed seed"
    COMMAND fuzz_frame_decoder 20000)
endif()
set_tests_properties("link/fuzz frame decoder with libFuzzer, fixed seed"
  PROPERTIES LABELS "unit" TIMEOUT 300)
