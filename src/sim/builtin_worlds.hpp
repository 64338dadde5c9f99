// The world files of data/worlds/, embedded into the library at build time (embed_worlds.cmake
// generates builtin_worlds.cpp), so the default world works without any installed data.
#pragma once

#include <vector>

namespace svnav::sim::detail {

struct BuiltinWorld {
  const char* name;  ///< file name without .yaml
  const char* yaml;  ///< file contents
};

/// Every embedded world, in file-name order.
std::vector<BuiltinWorld> builtin_worlds();

}  // namespace svnav::sim::detail
