// Helpers shared by the svnav command-line tools (not part of the library API).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace svnav::app {

/// Runs `body` and turns failures into a message on stderr and an exit code:
/// 0 success; 1 svnav::Error or other runtime failure ("<tool>: error: <what>");
/// CLI11 parse errors use CLI11's codes (help/version print and return 0).
int run(CLI::App& cli, int argc, char** argv, const std::function<int()>& body);

/// Exit code for a mode or option combination that is recognised but not implemented yet.
inline constexpr int kNotImplemented = 3;

/// Prints "<tool>: <what> is not implemented yet" to stderr and returns kNotImplemented.
int not_implemented(const std::string& tool, const std::string& what);

}  // namespace svnav::app
