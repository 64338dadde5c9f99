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
