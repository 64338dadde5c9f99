# Shared settings for every target the project builds (library, apps, tests).
# Warnings and sanitizers are PRIVATE target options, never global flags, so projects that
# add_subdirectory(svnav) keep their own settings.

function(svnav_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
    if(SVNAV_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endif()
  if(SVNAV_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # GCC 12's -Wmaybe-uninitialized reports false positives in libstdc++ (std::function in
      # <regex>) once ASan instrumentation changes inlining; GCC documents the warning as
      # unreliable under sanitizers.
      target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
    endif()
  endif()
endfunction()

# svnav_add_library(<target> EXPORT_NAME <name> [STATIC] [SOURCES <files>...])
# One exported svnav library: alias svnav::<name>, install/export name <name>, output name
# <target>, position-independent code (static archives link into consumers' shared objects), the
# public include tree for the build and the install, the calling directory's private headers,
# and svnav_target_defaults().
function(svnav_add_library target)
  cmake_parse_arguments(ARG "STATIC" "EXPORT_NAME" "SOURCES" ${ARGN})
  if(NOT ARG_EXPORT_NAME)
    message(FATAL_ERROR "svnav_add_library(${target}): EXPORT_NAME is required")
  endif()
  if(ARG_STATIC)
    add_library(${target} STATIC ${ARG_SOURCES})
  else()
    add_library(${target} ${ARG_SOURCES})
  endif()
  add_library(svnav::${ARG_EXPORT_NAME} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${ARG_EXPORT_NAME} OUTPUT_NAME ${target}
                                             POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${target}
    PUBLIC
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
      $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE
      ${CMAKE_CURRENT_SOURCE_DIR})
  svnav_target_defaults(${target})
endfunction()
