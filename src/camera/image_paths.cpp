// expand_image_paths: globs, printf-style patterns, directories and list files.
#include <glob.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/error.hpp"

namespace fs = std::filesystem;

namespace svnav {
namespace {

bool is_image_file_name(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const char* const kExtensions[] = {".jpg",  ".jpeg", ".png", ".bmp", ".tif",
                                            ".tiff", ".pgm",  ".ppm", ".pnm", ".webp"};
  return std::any_of(std::begin(kExtensions), std::end(kExtensions),
                     [&](const char* e) { return ext == e; });
}

// Natural order: runs of digits compare by value, so left2.jpg sorts before left10.jpg
// (std::sort on strings would not; no standard or OpenCV helper does this).
bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      // Compare by value: strip leading zeros, then by length, then lexicographically.
      size_t zi = i, zj = j;
      while (zi + 1 < ei && a[zi] == '0') ++zi;
      while (zj + 1 < ej && b[zj] == '0') ++zj;
      if (ei - zi != ej - zj) return ei - zi < ej - zj;
      const int c = a.compare(zi, ei - zi, b, zj, ej - zj);
      if (c != 0) return c < 0;
      if (ei - i != ej - j) return ei - i < ej - j;  // fewer leading zeros first
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void natural_sort(std::vector<std::string>& paths) {
  std::sort(paths.begin(), paths.end(), natural_less);
}

std::vector<std::string> from_directory(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file(ec) && is_image_file_name(e.path().string()))
      out.push_back(e.path().string());
  }
  if (ec) throw Error("'" + dir + "': cannot list directory (" + ec.message() + ")");
  natural_sort(out);
  return out;
}

std::vector<std::string> from_glob(const std::string& pattern) {
  glob_t g{};
  // Unreadable or missing folders simply match nothing (no GLOB_ERR).
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) {
      std::error_code ec;
      if (fs::is_regular_file(g.gl_pathv[i], ec)) out.emplace_back(g.gl_pathv[i]);
    }
  }
  ::globfree(&g);
  if (rc == GLOB_NOSPACE)
    throw Error("'" + pattern + "': cannot expand the pattern (out of memory)");
  natural_sort(out);
  return out;
}

// A printf-style integer conversion in the file name: "%d", "%4d", "%04d", "%u", "%i".
struct PrintfPattern {
  std::string prefix, suffix, conversion;
};

std::optional<PrintfPattern> parse_printf(const std::string& name) {
  static const std::regex kConversion("%(0?[1-9]?[0-9]?)[diu]");
  std::smatch m;
  std::string rest = name;
  // Ignore "%%" (a literal percent sign) by looking for the first real conversion.
  size_t offset = 0;
  while (
      std::regex_search(rest.cbegin() + static_cast<long>(offset), rest.cend(), m, kConversion)) {
    const size_t pos = offset + static_cast<size_t>(m.position(0));
    if (pos > 0 && rest[pos - 1] == '%') {
      offset = pos + 1;
      continue;
    }
    PrintfPattern p;
    p.prefix = rest.substr(0, pos);
    p.conversion = m.str(0);
    p.suffix = rest.substr(pos + p.conversion.size());
    if (p.suffix.find('%') != std::string::npos) return std::nullopt;  // one conversion only
    return p;
  }
  return std::nullopt;
}

std::vector<std::string> from_printf(const fs::path& dir, const PrintfPattern& p) {
  std::vector<std::pair<long, std::string>> found;
  std::error_code ec;
  const fs::path list_dir = dir.empty() ? fs::path(".") : dir;
  for (const fs::directory_entry& e : fs::directory_iterator(list_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= p.prefix.size() + p.suffix.size()) continue;
    if (name.compare(0, p.prefix.size(), p.prefix) != 0) continue;
    if (name.compare(name.size() - p.suffix.size(), p.suffix.size(), p.suffix) != 0) continue;
    const std::string digits =
        name.substr(p.prefix.size(), name.size() - p.prefix.size() - p.suffix.size());
    if (digits.empty() || digits.size() > 9 ||
        !std::all_of(digits.begin(), digits.end(),
                     [](unsigned char c) { return std::isdigit(c) != 0; }))
      continue;
    const long index = std::stol(digits);
    // Accept only names the pattern itself would print for this index (so "%02d" does not
    // match "left1.jpg" and "%d" does not match "left01.jpg").
    char printed[32];
    std::snprintf(printed, sizeof printed, p.conversion.c_str(), static_cast<int>(index));
    if (digits != printed) continue;
    if (e.is_regular_file(ec)) found.emplace_back(index, (dir / name).string());
  }
  if (ec) throw Error("'" + list_dir.string() + "': cannot list directory (" + ec.message() + ")");
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

std::vector<std::string> from_list_file(const std::string& list) {
  std::ifstream in(list);
  if (!in) throw Error("'" + list + "': cannot read the list file");
  const fs::path base = fs::path(list).parent_path();
  std::vector<std::string> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto last = line.find_last_not_of(" \t\r");
    fs::path p = line.substr(first, last - first + 1);
    if (p.is_relative()) p = base / p;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      throw Error("'" + list + "' line " + std::to_string(line_no) + ": no such file '" +
                  p.string() + "'");
    out.push_back(p.string());
  }
  return out;
}

}  // namespace

std::vector<std::string> expand_image_paths(const std::string& spec) {
  require(!spec.empty(), "image set: empty specification");
  std::error_code ec;
  std::vector<std::string> out;
  const fs::path path(spec);
  if (fs::is_directory(path, ec)) {
    out = from_directory(spec);
  } else if (fs::is_regular_file(path, ec)) {
    out = is_image_file_name(spec) ? std::vector<std::string>{spec} : from_list_file(spec);
  } else if (auto p = parse_printf(path.filename().string())) {
    out = from_printf(path.parent_path(), *p);
  } else if (spec.find_first_of("*?[") != std::string::npos) {
    out = from_glob(spec);
  } else {
    throw Error("'" + spec + "': no such file or directory");
  }
  if (out.empty()) throw Error("'" + spec + "': no image files match");
  return out;
}

}  // namespace svnav
