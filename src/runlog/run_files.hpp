// Run directory files shared by the writer and the reader: manifest JSON and durable writes.
#pragma once

#include <string>

#include "svnav/runlog.hpp"

namespace svnav::runlog {

/// Serialises a manifest (filling software version and start time when empty). Throws Error
/// when config_json or a section is not valid JSON or a section name is empty.
std::string manifest_to_json(const Manifest& manifest);

/// Parses manifest.json text; `origin` names the file in error messages.
Manifest manifest_from_json(const std::string& text, const std::string& origin);

/// Writes `data` to `path` through a temporary file in the same directory, fsync and rename, so
/// the file is either absent or complete, also across power loss. Throws Error on failure.
void write_file_durably(const std::string& path, const std::string& data);

/// Throws Error unless `run_dir` is an existing directory with a manifest.json in it.
void require_run_directory(const std::string& run_dir);

}  // namespace svnav::runlog
