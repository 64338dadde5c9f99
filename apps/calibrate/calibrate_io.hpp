// svnav-calibrate helpers: argument parsing and atomic file output (app-only, not library API).
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace svnav::calibrate_app {

/// Parses "WxH" (e.g. "9x6", "640x480"); throws svnav::Error naming `option` otherwise.
cv::Size parse_size(const std::string& text, const std::string& option);

/// Splits "L,R" into two non-empty names; throws svnav::Error naming `option` and saying
/// `what` was expected ("devices 'LEFT,RIGHT' ...").
std::vector<std::string> parse_pair(const std::string& text, const std::string& option,
                                    const std::string& what);

/// Expands each specification (svnav::expand_image_paths) and concatenates the results; errors
/// name `option`.
std::vector<std::string> expand_all(const std::vector<std::string>& specs,
                                    const std::string& option);

/// Writes `content` to `path` through a temporary file in the same folder and a rename, so an
/// existing file is replaced only by a complete new one. Creates missing parent folders.
/// Throws svnav::Error when the file cannot be written.
void write_file_atomically(const std::string& path, const std::string& content);

/// Encodes `image` as PNG and writes it atomically.
void write_png_atomically(const std::string& path, const cv::Mat& image);

}  // namespace svnav::calibrate_app
