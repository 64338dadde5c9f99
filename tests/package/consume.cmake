# cmake -DSVNAV_BUILD_DIR=... -DEXAMPLES_DIR=... -DWORK_DIR=... [-DDATA_DIR=opencv-doc data]
#       [-DMAKE_EXAMPLE_DATA=make_example_data] -P consume.cmake
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

run(${CMAKE_COMMAND} --install ${SVNAV_BUILD_DIR} --prefix ${prefix})
foreach(f lib/cmake/svnav/svnavConfig.cmake lib/cmake/svnav/svnavConfigVersion.cmake
          lib/cmake/svnav/svnavTargets.cmake include/svnav/svnav.hpp include/svnav/version.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install is missing ${f}")
  endif()
endforeach()

if(NOT BUILD_TYPE)
  set(BUILD_TYPE Release)
endif()
set(extra)
if(SANITIZE)
  # The installed static libraries were built with ASan/UBSan: the consumer must link them too.
  list(APPEND extra "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined"
                    "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined")
endif()
run(${CMAKE_COMMAND} -S ${EXAMPLES_DIR} -B ${WORK_DIR}/build -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_BUILD_TYPE=${BUILD_TYPE} ${extra})
include(ProcessorCount)
ProcessorCount(n)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build --parallel ${n})
# Examples that register a self-check with CTest in the consumer project (rig_depth).
run(${CMAKE_COMMAND} -E chdir ${WORK_DIR}/build ${CMAKE_CTEST_COMMAND} --output-on-failure)
message(STATUS "${last_output}")

include(${CMAKE_CURRENT_LIST_DIR}/run_examples.cmake)
