// Atomic output files for svnav::reconstruction (private).
#pragma once

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <system_error>

#include "svnav/error.hpp"

namespace svnav {

/// Calls `write(tmp)` with "<dir>/.<name>.tmp" and renames the result to `path` when it returns
/// true, so a reader (or a Ctrl-C) never sees a partial file. Throws Error, leaving no temporary
/// behind, when writing or renaming fails.
inline void publish_file(const std::string& path,
                         const std::function<bool(const std::string&)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
  std::error_code ec;
  bool ok = false;
  try {
    ok = write(tmp.string());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  if (ok) fs::rename(tmp, target, ec);
  if (!ok || ec) {
    fs::remove(tmp, ec);
    throw Error(path +
                (ok ? ": cannot rename the temporary file into place" : ": cannot write the file"));
  }
}

}  // namespace svnav
