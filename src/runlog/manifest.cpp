#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "run_files.hpp"
#include "svnav/error.hpp"
#include "svnav/version.hpp"

namespace svnav {
namespace runlog {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFormatName = "svnav-runlog";

json parse_json_text(const std::string& text, const std::string& what) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(what + " is not valid JSON: " + e.what());
  }
}

std::string errno_text() {
  return std::strerror(errno);
}

void write_all(int fd, const char* data, std::size_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(path + ": write failed: " + errno_text());
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

template <typename T>
T field(const json& j, const char* key, const std::string& origin, const char* rule) {
  const auto it = j.find(key);
  if (it == j.end()) throw Error(origin + ": key '" + key + "' is missing");
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    throw Error(origin + ": key '" + key + "' must be " + rule);
  }
}

}  // namespace

std::string manifest_to_json(const Manifest& m) {
  json j;
  j["format"] = kFormatName;
  j["format_version"] = kRunLogFormatVersion;
  j["software_version"] = m.software_version.empty() ? std::string(kVersion) : m.software_version;
  if (m.start_time_utc.empty()) {
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    j["start_time_utc"] =
        format_iso8601_utc(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count());
  } else {
    j["start_time_utc"] = m.start_time_utc;
  }
  j["records_file"] = kRecordsFileName;
  if (m.rig) {
    j["rig_file"] = kRigFileName;
    j["rig_yaml"] = stereo_rig_to_yaml(*m.rig);
  } else {
    j["rig_file"] = nullptr;
    j["rig_yaml"] = nullptr;
  }
  j["config"] = parse_json_text(m.config_json, "Manifest.config_json");
  json sections = json::object();
  for (const auto& [name, text] : m.sections_json) {
    require(!name.empty(), "Manifest.sections_json: section names must be non-empty");
    sections[name] = parse_json_text(text, "Manifest.sections_json[\"" + name + "\"]");
  }
  j["sections"] = sections;
  return j.dump(2) + "\n";
}

Manifest manifest_from_json(const std::string& text, const std::string& origin) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(origin + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw Error(origin + ": must hold a JSON object");
  const auto format = j.find("format");
  if (format == j.end() || !format->is_string() || format->get<std::string>() != kFormatName)
    throw Error(origin + ": not a svnav run manifest (key 'format' must be \"" +
                std::string(kFormatName) + "\")");
  Manifest m;
  m.format_version = field<int>(j, "format_version", origin, "an integer");
  if (m.format_version < 1)
    throw Error(origin + ": key 'format_version' must be >= 1, got " +
                std::to_string(m.format_version));
  if (m.format_version > kRunLogFormatVersion)
    throw Error(origin + ": format_version " + std::to_string(m.format_version) +
                " is newer than this library's " + std::to_string(kRunLogFormatVersion) +
                " (software " + kVersion + ")");
  m.software_version = field<std::string>(j, "software_version", origin, "a string");
  m.start_time_utc = field<std::string>(j, "start_time_utc", origin, "a string");
  const auto rig = j.find("rig_yaml");
  if (rig != j.end() && !rig->is_null()) {
    if (!rig->is_string()) throw Error(origin + ": key 'rig_yaml' must be a string or null");
    m.rig = stereo_rig_from_yaml(rig->get<std::string>(), origin + " (rig_yaml)");
  }
  const auto config = j.find("config");
  m.config_json = config == j.end() ? "{}" : config->dump();
  const auto sections = j.find("sections");
  if (sections != j.end()) {
    if (!sections->is_object()) throw Error(origin + ": key 'sections' must be an object");
    for (const auto& [name, value] : sections->items()) m.sections_json[name] = value.dump();
  }
  return m;
}

void write_file_durably(const std::string& path, const std::string& data) {
  const fs::path target(path);
  const std::string tmp =
      (target.parent_path() / ("." + target.filename().string() + ".tmp")).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(tmp + ": cannot create: " + errno_text());
  try {
    write_all(fd, data.data(), data.size(), tmp);
    if (::fsync(fd) != 0) throw Error(tmp + ": fsync failed: " + errno_text());
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw Error(tmp + ": close failed: " + errno_text());
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw Error(path + ": rename failed: " + why);
  }
  // Make the rename itself durable.
  const std::string dir = target.parent_path().empty() ? "." : target.parent_path().string();
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void require_run_directory(const std::string& run_dir) {
  std::error_code ec;
  const fs::file_status st = fs::status(run_dir, ec);
  if (!fs::exists(st)) throw Error(run_dir + ": run directory does not exist");
  if (!fs::is_directory(st)) throw Error(run_dir + ": not a directory");
  if (!fs::exists(fs::path(run_dir) / kManifestFileName, ec))
    throw Error(run_dir + ": not a svnav run directory (no " + kManifestFileName + ")");
}

}  // namespace runlog

std::string format_iso8601_utc(int64_t unix_time_ns) {
  const int64_t ms_total =
      unix_time_ns >= 0 ? unix_time_ns / 1000000 : -((-unix_time_ns + 999999) / 1000000);
  int64_t seconds = ms_total / 1000;
  int64_t ms = ms_total % 1000;
  if (ms < 0) {
    ms += 1000;
    seconds -= 1;
  }
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

Manifest read_manifest(const std::string& run_dir) {
  runlog::require_run_directory(run_dir);
  const std::string path = (std::filesystem::path(run_dir) / kManifestFileName).string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(path + ": read failed");
  return runlog::manifest_from_json(text.str(), path);
}

}  // namespace svnav
