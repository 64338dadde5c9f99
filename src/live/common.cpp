// Live view: the serve address, the token, the goal request, the parameter rules and the
// scheduling of the server's threads.
#include <nlohmann/json.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <random>
#include <string>

#include "svnav/error.hpp"
#include "svnav/live_view.hpp"

namespace svnav::live {

namespace {

bool is_ipv4(const std::string& s) {
  int parts = 0;
  std::size_t i = 0;
  while (i <= s.size()) {
    std::size_t j = i;
    while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
    if (j == i || j - i > 3 || std::stoi(s.substr(i, j - i)) > 255) return false;
    ++parts;
    if (j == s.size()) break;
    if (s[j] != '.') return false;
    i = j + 1;
  }
  return parts == 4;
}

}  // namespace

ServeAddress parse_serve_address(const std::string& spec) {
  ServeAddress a;
  std::string port = spec;
  const auto colon = spec.rfind(':');
  if (colon != std::string::npos) {
    a.host = spec.substr(0, colon);
    port = spec.substr(colon + 1);
    if (a.host == "localhost") a.host = "127.0.0.1";
    require(is_ipv4(a.host), "--serve: '" + a.host +
                                 "' is not an IPv4 address (ADDR:PORT, e.g. 127.0.0.1:8080 or "
                                 "0.0.0.0:8080)");
  }
  require(
      !port.empty() && port.size() <= 5 &&
          port.find_first_not_of("0123456789") == std::string::npos,
      "--serve expects [ADDR:]PORT with PORT in 0..65535 (0 = a free port), got '" + spec + "'");
  a.port = std::stoi(port);
  require(a.port <= 65535, "--serve: port " + port + " is above 65535");
  return a;
}

void LiveServerParams::validate() const {
  require(!address.host.empty() && address.port >= 0 && address.port <= 65535,
          "LiveServerParams.address: host must be set and port in 0..65535");
  if (!token.empty()) {
    require(token.size() >= 8, "LiveServerParams.token must have at least 8 characters");
    for (const char c : token) {
      require(std::isgraph(static_cast<unsigned char>(c)) != 0,
              "LiveServerParams.token must not contain whitespace or control characters");
    }
  }
  require(max_clients >= 1 && max_clients <= 64, "LiveServerParams.max_clients must be in 1..64");
  require(max_fps > 0.0 && max_fps <= 60.0, "LiveServerParams.max_fps must be in (0, 60] Hz");
  require(jpeg_quality >= 10 && jpeg_quality <= 100,
          "LiveServerParams.jpeg_quality must be in 10..100");
  require(max_body_bytes >= 64, "LiveServerParams.max_body_bytes must be >= 64");
  require(io_timeout_s > 0.0 && io_timeout_s <= 60.0,
          "LiveServerParams.io_timeout_s must be in (0, 60] s");
  require(max_map_points >= 100, "LiveServerParams.max_map_points must be >= 100");
  require(map_min_step_m >= 0.0, "LiveServerParams.map_min_step_m must be >= 0 m");
  require(priority == ServerPriority::Normal || priority == ServerPriority::Nice ||
              priority == ServerPriority::Idle,
          "LiveServerParams.priority must be Normal, Nice or Idle");
  require(nice >= 0 && nice <= 19, "LiveServerParams.nice must be in 0..19");
}

const char* to_string(ServerPriority p) {
  switch (p) {
    case ServerPriority::Normal:
      return "normal";
    case ServerPriority::Nice:
      return "nice";
    case ServerPriority::Idle:
      return "idle";
  }
  return "unknown";
}

ServerPriority parse_server_priority(const std::string& name) {
  if (name == "normal") return ServerPriority::Normal;
  if (name == "nice") return ServerPriority::Nice;
  if (name == "idle") return ServerPriority::Idle;
  throw Error("unknown live view priority '" + name + "' (expected idle, nice or normal)");
}

namespace {
// On Linux a thread id is a valid PRIO_PROCESS target: the nice value of this thread only.
id_t this_tid() {
  return static_cast<id_t>(::syscall(SYS_gettid));
}
}  // namespace

ServerPriority lower_this_thread(ServerPriority p, int nice) {
  if (p == ServerPriority::Idle) {
    sched_param sp{};
    sp.sched_priority = 0;
    if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &sp) == 0) return ServerPriority::Idle;
  }
  if (p == ServerPriority::Normal || nice <= 0) return ServerPriority::Normal;
  const int now = getpriority(PRIO_PROCESS, this_tid());
  if (now >= 19 || setpriority(PRIO_PROCESS, this_tid(), std::min(19, now + nice)) != 0) {
    return ServerPriority::Normal;
  }
  return ServerPriority::Nice;
}

ServerPriority this_thread_priority() {
  int policy = 0;
  sched_param sp{};
  if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0 && policy == SCHED_IDLE) {
    return ServerPriority::Idle;
  }
  return getpriority(PRIO_PROCESS, this_tid()) > getpriority(PRIO_PROCESS, getpid())
             ? ServerPriority::Nice
             : ServerPriority::Normal;
}

std::string random_token() {
  std::random_device rd;
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 4; ++i) {
    uint32_t v = rd();
    for (int k = 0; k < 8; ++k, v >>= 4) t += hex[v & 15u];
  }
  return t;
}

bool token_matches(const std::string& given, const std::string& expected) {
  if (given.size() != expected.size() || expected.empty()) return false;
  unsigned diff = 0;
  for (std::size_t i = 0; i < given.size(); ++i) {
    diff |= static_cast<unsigned char>(given[i]) ^ static_cast<unsigned char>(expected[i]);
  }
  return diff == 0;
}

GoalRequest parse_goal_request(const std::string& body) {
  const nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  require(!j.is_discarded(), "the body is not JSON");
  require(j.is_object(), "the body must be a JSON object");
  GoalRequest g;
  if (j.contains("clear")) {
    require(j["clear"].is_boolean() && j["clear"].get<bool>(), "\"clear\" must be true");
    g.clear = true;
    return g;
  }
  for (const char* key : {"x_m", "y_m"}) {
    require(j.contains(key) && j[key].is_number(),
            std::string("\"") + key + "\" must be a number (m)");
    const double v = j[key].get<double>();
    require(std::isfinite(v) && std::abs(v) <= 1000.0,
            std::string("\"") + key + "\" must be finite and within +-1000 m");
  }
  g.x_m = j["x_m"].get<double>();
  g.y_m = j["y_m"].get<double>();
  return g;
}

}  // namespace svnav::live
