// svnav::Error and the status type for expected per-frame outcomes.
//
// Three kinds of failure, three mechanisms:
//  - programmer bugs (violated preconditions inside the library) -> assert;
//  - bad external input (files, parameters, devices) -> throw svnav::Error whose message states
//    the rule that was broken ("MatcherParams.window must be odd and in 5..21, got 4");
//  - expected per-frame outcomes (no board answered, CRC mismatch, no match) -> return a status
//    or std::optional; never an exception.
#pragma once

#include <stdexcept>
#include <string>

namespace svnav {

/// The one exception type the library throws. Derives from std::runtime_error so callers can
/// catch it generically; the message names the offending input and the rule it breaks.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
  explicit Error(const char* what) : std::runtime_error(what) {}
};

/// Throws Error(message) when `condition` is false. For validating external input, not for
/// internal invariants (use assert for those).
inline void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace svnav
