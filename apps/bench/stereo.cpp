// svnav-bench stereo: BlockMatcher speed and accuracy against OpenCV's StereoBM (and optionally
// StereoSGBM) with the same parameters and thread count, in the same process and run.
// svnav-bench reproject: reproject_to_cloud against cv::reprojectImageTo3D.
// Each prints one JSON line on stdout.
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/matcher.hpp"
#include "svnav/stereo_rig.hpp"
#include "svnav/triangulation.hpp"

namespace svnav::bench {
namespace {

// ---- small helpers ------------------------------------------------------------------------

/// One flat JSON object, fields in insertion order.
class JsonLine {
 public:
  JsonLine& add(const std::string& key, double v, int precision = 4) {
    std::ostringstream s;
    s.precision(precision);
    s << std::fixed << v;
    return raw(key, std::isfinite(v) ? s.str() : "null");
  }
  JsonLine& add(const std::string& key, int v) { return raw(key, std::to_string(v)); }
  JsonLine& add(const std::string& key, const std::string& v) {
    std::string quoted = "\"";
    for (char c : v) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    return raw(key, quoted + "\"");
  }
  JsonLine& add(const std::string& key, const JsonLine& object) { return raw(key, object.str()); }
  std::string str() const { return "{" + body_ + "}"; }

 private:
  JsonLine& raw(const std::string& key, const std::string& value) {
    body_ += (body_.empty() ? "\"" : ",\"") + key + "\":" + value;
    return *this;
  }
  std::string body_;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Wall-clock and process CPU time of one call, ms. CPU time (all threads of the process) leaves
/// out the time the process waits while others run, which inflates wall-clock times on a shared
/// machine.
struct Elapsed {
  double wall_ms = 0.0, cpu_ms = 0.0;
};

double cpu_now_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

Elapsed elapsed(const std::function<void()>& f) {
  const double c0 = cpu_now_ms();
  const auto t0 = std::chrono::steady_clock::now();
  f();
  const auto t1 = std::chrono::steady_clock::now();
  return {std::chrono::duration<double, std::milli>(t1 - t0).count(), cpu_now_ms() - c0};
}

/// Runs every function once to warm up, then `repeat` rounds in which each runs once (so noise
/// from other processes hits all alike); returns the median times of each.
std::vector<Elapsed> time_interleaved(const std::vector<std::function<void()>>& fns, int repeat) {
  for (const auto& f : fns) f();
  std::vector<std::vector<double>> wall(fns.size()), cpu(fns.size());
  for (int i = 0; i < repeat; ++i) {
    for (std::size_t k = 0; k < fns.size(); ++k) {
      const Elapsed e = elapsed(fns[k]);
      wall[k].push_back(e.wall_ms);
      cpu[k].push_back(e.cpu_ms);
    }
  }
  std::vector<Elapsed> medians;
  for (std::size_t k = 0; k < fns.size(); ++k) medians.push_back({median(wall[k]), median(cpu[k])});
  return medians;
}

cv::Mat read_image(const std::string& path, int flags) {
  cv::Mat m = cv::imread(path, flags);
  require(!m.empty(), "cannot read image '" + path + "'");
  return m;
}

/// Image geometry options shared by both subcommands.
struct SizeOptions {
  std::string resize;  // "WxH"
  double scale = 0.0;

  void add_to(CLI::App* app) {
    auto* r =
        app->add_option("--resize", resize,
                        "Resize both images to WxH px before matching (default: keep the size)")
            ->capture_default_str();
    auto* s = app->add_option("--scale", scale, "Scale both images by this factor (0 = keep)")
                  ->capture_default_str()
                  ->check(CLI::Range(0.0, 16.0));
    r->excludes(s);
  }

  cv::Size target(cv::Size original) const {
    if (!resize.empty()) {
      int w = 0, h = 0;
      char x = 0;
      std::istringstream in(resize);
      require(static_cast<bool>(in >> w >> x >> h) && x == 'x' && w > 0 && h > 0 && in.eof(),
              "--resize must look like 640x480, got '" + resize + "'");
      return {w, h};
    }
    if (scale > 0.0) {
      return {std::max(1, static_cast<int>(std::lround(original.width * scale))),
              std::max(1, static_cast<int>(std::lround(original.height * scale)))};
    }
    return original;
  }
};

/// Grey left/right images at the requested size.
struct Pair {
  cv::Mat left, right;
  double x_scale = 1.0;  // new width / original width (disparities scale with it)
};

Pair load_pair(const std::string& left, const std::string& right, const SizeOptions& size) {
  Pair p;
  cv::Mat l = read_image(left, cv::IMREAD_GRAYSCALE);
  cv::Mat r = read_image(right, cv::IMREAD_GRAYSCALE);
  require(l.size() == r.size(), "left and right images differ in size");
  const cv::Size target = size.target(l.size());
  p.x_scale = static_cast<double>(target.width) / l.cols;
  if (target == l.size()) {
    p.left = l;
    p.right = r;
  } else {
    cv::resize(l, p.left, target, 0, 0, cv::INTER_AREA);
    cv::resize(r, p.right, target, 0, 0, cv::INTER_AREA);
  }
  return p;
}

// ---- accuracy against ground truth ----------------------------------------------------------

struct Accuracy {
  double density = 0, bad1 = 0, bad2 = 0, bad2_all = 0;

  void add_to(JsonLine& j) const {
    j.add("density", density).add("bad1", bad1).add("bad2", bad2).add("bad2_all", bad2_all);
  }
};

/// Ground truth in px at the matching size (0 = unknown): GT value / gt_scale, resized with
/// nearest neighbour (no mixing of unknown pixels), multiplied by the horizontal image scale.
cv::Mat load_ground_truth(const std::string& path, double gt_scale, cv::Size original,
                          cv::Size target) {
  cv::Mat raw = read_image(path, cv::IMREAD_UNCHANGED);
  require(raw.channels() == 1, "ground truth '" + path + "' must be single-channel");
  require(raw.size() == original, "ground truth '" + path + "' must have the images' size");
  cv::Mat gt;
  raw.convertTo(gt, CV_32F, 1.0 / gt_scale);
  if (target != original) {
    cv::Mat scaled;
    cv::resize(gt, scaled, target, 0, 0, cv::INTER_NEAREST);
    gt = scaled * (static_cast<double>(target.width) / original.width);
  }
  return gt;
}

Accuracy score(const cv::Mat& disparity_px16, const cv::Mat& gt) {
  long known = 0, valid = 0, bad1 = 0, bad2 = 0;
  for (int y = 0; y < gt.rows; ++y) {
    const float* g = gt.ptr<float>(y);
    const int16_t* d = disparity_px16.ptr<int16_t>(y);
    for (int x = 0; x < gt.cols; ++x) {
      if (!(g[x] > 0.0f)) continue;
      ++known;
      if (d[x] == kInvalidDisparity16) continue;
      ++valid;
      const double err = std::abs(d[x] / static_cast<double>(kDisparityScale) - g[x]);
      bad1 += err > 1.0;
      bad2 += err > 2.0;
    }
  }
  Accuracy a;
  if (known > 0) {
    a.density = static_cast<double>(valid) / known;
    a.bad2_all = static_cast<double>(bad2 + (known - valid)) / known;
  }
  if (valid > 0) {
    a.bad1 = static_cast<double>(bad1) / valid;
    a.bad2 = static_cast<double>(bad2) / valid;
  }
  return a;
}

// ---- matcher options ------------------------------------------------------------------------

struct MatchOptions {
  MatcherParams params;
  std::string prefilter = "xsobel";
  bool no_subpixel = false;

  void add_to(CLI::App* app) {
    MatcherParams& p = params;
    app->add_option("--num-disparities", p.num_disparities,
                    "Disparities searched, count of 1 px steps")
        ->capture_default_str();
    app->add_option("--min-disparity", p.min_disparity, "Smallest disparity searched (px)")
        ->capture_default_str();
    app->add_option("--window", p.window, "SAD window side (px, odd, 5..21)")
        ->capture_default_str();
    app->add_option("--threads", p.threads, "Threads for svnav and OpenCV alike (count)")
        ->capture_default_str();
    app->add_option("--prefilter", prefilter, "Prefilter: xsobel or normalized")
        ->capture_default_str()
        ->check(CLI::IsMember({"xsobel", "normalized"}));
    app->add_option("--prefilter-size", p.prefilter_size,
                    "Normalized prefilter window side (px, odd, 5..255)")
        ->capture_default_str();
    app->add_option("--prefilter-cap", p.prefilter_cap,
                    "Prefilter clamp (grey levels of the response, 1..63)")
        ->capture_default_str();
    app->add_option("--texture-threshold", p.texture_threshold,
                    "Minimum window texture: sum over the window of |response - cap| (0 disables)")
        ->capture_default_str();
    app->add_option("--uniqueness-ratio", p.uniqueness_ratio, "Uniqueness margin (percent)")
        ->capture_default_str();
    app->add_option("--lr-max-diff", p.lr_max_diff,
                    "Left-right check tolerance (px, negative disables)")
        ->capture_default_str();
    app->add_option("--speckle-window", p.speckle_window,
                    "Speckle filter: smallest kept region (px, 0 disables)")
        ->capture_default_str();
    app->add_option("--speckle-range", p.speckle_range,
                    "Speckle filter: max step within a region (px)")
        ->capture_default_str();
    app->add_flag("--no-subpixel", no_subpixel,
                  "Integer disparities only (off by default: sub-pixel)");
    app->add_option("--simd", p.simd_target,
                    "Force svnav's SIMD target (e.g. SSSE3, AVX2; empty = best available)")
        ->capture_default_str();
  }

  MatcherParams resolved(MatcherBackend backend) const {
    MatcherParams p = params;
    p.backend = backend;
    p.prefilter = prefilter == "xsobel" ? Prefilter::kXSobel : Prefilter::kNormalizedResponse;
    p.subpixel = !no_subpixel;
    return p;
  }
};

// ---- stereo -----------------------------------------------------------------------------------

struct StereoArgs {
  std::string left, right, gt;
  double gt_scale = 1.0;
  SizeOptions size;
  MatchOptions match;
  int repeat = 31;
  bool sgbm = false;
  int sgbm_block = 3;
  std::string sgbm_mode = "sgbm";
  bool bm_border = false;
  bool all_simd = false;
};

/// OpenCV's StereoSGBM as its own sample (samples/cpp/stereo_match.cpp) configures it: block
/// size 3 by default, P1 = 8 * cn * block^2, P2 = 32 * cn * block^2 (cn = 1: grey), prefilter
/// cap 63, uniqueness 10, speckle window 100 and range 32, disp12MaxDiff 1; the disparity range
/// is the benchmark's. Not svnav's parameters: SGBM's smoothness terms want small blocks.
cv::Ptr<cv::StereoSGBM> make_fair_sgbm(const MatcherParams& p, int block, const std::string& mode) {
  const int modes[] = {cv::StereoSGBM::MODE_SGBM, cv::StereoSGBM::MODE_HH,
                       cv::StereoSGBM::MODE_SGBM_3WAY, cv::StereoSGBM::MODE_HH4};
  const char* names[] = {"sgbm", "hh", "3way", "hh4"};
  int m = -1;
  for (int i = 0; i < 4; ++i) {
    if (mode == names[i]) m = modes[i];
  }
  require(m >= 0, "--sgbm-mode must be sgbm, hh, 3way or hh4, got '" + mode + "'");
  require(block >= 1 && block % 2 == 1, "--sgbm-block must be odd and >= 1");
  require(p.num_disparities % 16 == 0, "--sgbm needs --num-disparities a multiple of 16");
  return cv::StereoSGBM::create(p.min_disparity, p.num_disparities, block, 8 * block * block,
                                32 * block * block, 1, 63, 10, 100, 32, m);
}

/// OpenCV's raw CV_16S output with kInvalidDisparity16 where OpenCV marks no match
/// ((min_disparity - 1) * 16).
cv::Mat opencv_to_svnav(const cv::Mat& raw, int min_disparity) {
  cv::Mat out = raw.clone();
  const int lowest = min_disparity * kDisparityScale;
  out.setTo(kInvalidDisparity16, raw < lowest);
  return out;
}

/// svnav's map with StereoBM's left border: the columns x < min_disparity + num_disparities - 1,
/// which StereoBM leaves invalid (it searches only pixels whose whole range fits), invalidated.
cv::Mat with_bm_border(const cv::Mat& disparity_px16, const MatcherParams& p) {
  cv::Mat out = disparity_px16.clone();
  const int border = std::min(out.cols, std::max(0, p.min_disparity + p.num_disparities - 1));
  if (border > 0) out.colRange(0, border).setTo(kInvalidDisparity16);
  return out;
}

/// --all-simd: svnav on every SIMD target compiled in and supported here (the portable fallback
/// excepted) and cv::StereoBM, all in the same interleaved rounds, at 64 disparities with a 9x9
/// window, at 176 with 7x7 (the other matcher options as given) and at svnav-drive's own setting
/// (drive_matcher_params(): 176 disparities, 9x9, texture threshold 30); prints a Markdown table.
int run_all_simd(const StereoArgs& a, const Pair& pair) {
  std::vector<std::string> targets;
  for (const std::string& t : available_simd_targets()) {
    if (t != "SCALAR" && t != "EMU128") targets.push_back(t);
  }
  std::cout << "| disparities | window | simd | svnav_ms | opencv_bm_ms | speed_ratio | "
               "svnav_cpu_ms | opencv_bm_cpu_ms | cpu_speed_ratio | texture_threshold |\n"
               "|---|---|---|---|---|---|---|---|---|---|\n";
  const MatcherParams drive = drive_matcher_params();
  // disparities, window, texture threshold (-1: as given)
  const int settings[3][3] = {
      {64, 9, -1}, {176, 7, -1}, {drive.num_disparities, drive.window, drive.texture_threshold}};
  for (const auto& setting : settings) {
    MatchOptions m = a.match;
    m.params.num_disparities = setting[0];
    m.params.window = setting[1];
    if (setting[2] >= 0) m.params.texture_threshold = setting[2];
    std::vector<std::unique_ptr<BlockMatcher>> matchers;
    std::vector<cv::Mat> maps(targets.size() + 1);
    std::vector<std::function<void()>> fns;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      MatcherParams p = m.resolved(MatcherBackend::kSvnav);
      p.simd_target = targets[i];
      matchers.push_back(std::make_unique<BlockMatcher>(p));
      fns.emplace_back([&, i] { matchers[i]->compute(pair.left, pair.right, maps[i]); });
    }
    cv::Ptr<cv::StereoBM> bm = make_opencv_stereo_bm(m.resolved(MatcherBackend::kOpenCvBM));
    fns.emplace_back([&] { bm->compute(pair.left, pair.right, maps.back()); });
    const std::vector<Elapsed> ms = time_interleaved(fns, a.repeat);
    const Elapsed& cv_ms = ms.back();
    char line[256];
    for (std::size_t i = 0; i < targets.size(); ++i) {
      std::snprintf(line, sizeof line,
                    "| %d | %d | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %d |", setting[0],
                    setting[1], targets[i].c_str(), ms[i].wall_ms, cv_ms.wall_ms,
                    cv_ms.wall_ms / ms[i].wall_ms, ms[i].cpu_ms, cv_ms.cpu_ms,
                    cv_ms.cpu_ms / ms[i].cpu_ms, m.params.texture_threshold);
      std::cout << line << "\n";
    }
  }
  std::cout << std::flush;
  return 0;
}

int run_stereo(const StereoArgs& a) {
  const Pair pair = load_pair(a.left, a.right, a.size);
  if (a.all_simd) return run_all_simd(a, pair);
  const MatcherParams svnav_params = a.match.resolved(MatcherBackend::kSvnav);
  const MatcherParams bm_params = a.match.resolved(MatcherBackend::kOpenCvBM);
  svnav_params.validate();
  bm_params.validate();
  cv::setNumThreads(svnav_params.threads);

  BlockMatcher svnav(svnav_params);
  BlockMatcher opencv_bm(bm_params);
  // Timed raw, without BlockMatcher's conversion of invalid values, so OpenCV is not charged.
  cv::Ptr<cv::StereoBM> raw_bm = make_opencv_stereo_bm(bm_params);
  cv::Mat d_svnav, d_bm, d_raw;
  const std::vector<Elapsed> ms =
      time_interleaved({[&] { svnav.compute(pair.left, pair.right, d_svnav); },
                        [&] { raw_bm->compute(pair.left, pair.right, d_raw); }},
                       a.repeat);
  opencv_bm.compute(pair.left, pair.right, d_bm);

  JsonLine j;
  j.add("width", pair.left.cols)
      .add("height", pair.left.rows)
      .add("num_disparities", svnav_params.num_disparities)
      .add("window", svnav_params.window)
      .add("threads", svnav_params.threads)
      .add("repeat", a.repeat)
      .add("simd", svnav.simd_target())
      .add("svnav_ms", ms[0].wall_ms, 3)
      .add("opencv_bm_ms", ms[1].wall_ms, 3)
      .add("speed_ratio", ms[1].wall_ms / ms[0].wall_ms, 3)
      .add("svnav_cpu_ms", ms[0].cpu_ms, 3)
      .add("opencv_bm_cpu_ms", ms[1].cpu_ms, 3)
      .add("cpu_speed_ratio", ms[1].cpu_ms / ms[0].cpu_ms, 3);

  cv::Mat gt;
  if (!a.gt.empty()) {
    const cv::Mat original = read_image(a.left, cv::IMREAD_GRAYSCALE);
    gt = load_ground_truth(a.gt, a.gt_scale, original.size(), pair.left.size());
    score(a.bm_border ? with_bm_border(d_svnav, svnav_params) : d_svnav, gt).add_to(j);
    JsonLine bm;
    score(d_bm, gt).add_to(bm);
    j.add("opencv_bm", bm);
  }
  if (a.sgbm) {
    cv::Ptr<cv::StereoSGBM> sgbm = make_fair_sgbm(svnav_params, a.sgbm_block, a.sgbm_mode);
    cv::Mat d_sgbm;
    JsonLine s;
    s.add("ms",
          time_interleaved({[&] { sgbm->compute(pair.left, pair.right, d_sgbm); }},
                           std::max(1, a.repeat / 5))[0]
              .wall_ms,
          3);
    if (!gt.empty()) score(opencv_to_svnav(d_sgbm, svnav_params.min_disparity), gt).add_to(s);
    j.add("opencv_sgbm", s);
  }
  std::cout << j.str() << std::endl;
  return 0;
}

// ---- reproject --------------------------------------------------------------------------------

struct ReprojectArgs {
  std::string left, right, rig;
  SizeOptions size;
  MatchOptions match;
  double focal_px = 550.0;
  double baseline_m = 0.063;
  double max_depth_m = 0.0;
  bool colour = false;
  int repeat = 51;
};

int run_reproject(const ReprojectArgs& a) {
  const Pair pair = load_pair(a.left, a.right, a.size);
  cv::setNumThreads(1);
  BlockMatcher matcher(a.match.resolved(MatcherBackend::kSvnav));
  cv::Mat disparity;
  matcher.compute(pair.left, pair.right, disparity);

  const StereoRig rig = a.rig.empty() ? StereoRig::ideal(pair.left.size(), a.focal_px, a.baseline_m)
                                      : load_stereo_rig(a.rig);
  cv::Mat q16;
  rig.Q.convertTo(q16, CV_64F);
  q16.col(2) /= kDisparityScale;  // lets OpenCV take the CV_16S map directly, its fastest route
  cv::Mat colour_image;
  if (a.colour) {
    cv::Mat c = read_image(a.left, cv::IMREAD_COLOR);
    cv::resize(c, colour_image, pair.left.size(), 0, 0, cv::INTER_AREA);
  }

  // OpenCV takes the CV_16S map with Q's disparity column divided by 16, or a float map in px
  // (converted outside the timing); the faster of the two is compared against.
  cv::Mat disparity_px;
  disparity.convertTo(disparity_px, CV_32F, 1.0 / kDisparityScale);
  OrganizedCloud cloud;
  cv::Mat xyz_cv, xyz_cv_float;
  const std::vector<Elapsed> ms = time_interleaved(
      {[&] { reproject_to_cloud(disparity, rig.Q, cloud, a.max_depth_m, colour_image); },
       [&] { cv::reprojectImageTo3D(disparity, xyz_cv, q16, false, CV_32F); },
       [&] { cv::reprojectImageTo3D(disparity_px, xyz_cv_float, rig.Q, false, CV_32F); }},
      a.repeat);
  const double opencv_ms = std::min(ms[1].wall_ms, ms[2].wall_ms);

  // Agreement on the points svnav keeps: |p - p_cv| / |p_cv|.
  double max_rel = 0.0;
  for (int y = 0; y < disparity.rows; ++y) {
    const cv::Vec3f* p = cloud.xyz.ptr<cv::Vec3f>(y);
    const cv::Vec3f* q = xyz_cv.ptr<cv::Vec3f>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (std::isnan(p[x][2])) continue;
      const double norm = cv::norm(q[x]);
      max_rel = std::max(max_rel, cv::norm(p[x] - q[x]) / norm);
    }
  }

  JsonLine j;
  j.add("width", disparity.cols)
      .add("height", disparity.rows)
      .add("points", cloud.count_points())
      .add("colour", a.colour ? "yes" : "no")
      .add("repeat", a.repeat)
      .add("svnav_ms", ms[0].wall_ms, 4)
      .add("opencv_ms", opencv_ms, 4)
      .add("opencv_int16_ms", ms[1].wall_ms, 4)
      .add("opencv_float_ms", ms[2].wall_ms, 4)
      .add("speed_ratio", opencv_ms / ms[0].wall_ms, 3)
      .add("max_rel_error", max_rel, 9);
  std::cout << j.str() << std::endl;
  return 0;
}

}  // namespace

Runner add_stereo(CLI::App& root) {
  auto* sub =
      root.add_subcommand("stereo", "Block matcher speed and accuracy against OpenCV StereoBM");
  auto args = std::make_shared<StereoArgs>();
  sub->add_option("--left", args->left, "Left image (rectified)")->required();
  sub->add_option("--right", args->right, "Right image (rectified)")->required();
  sub->add_option("--gt", args->gt,
                  "Ground-truth disparity image of the left view, 0 = unknown (none by default)");
  sub->add_option("--gt-scale", args->gt_scale, "Ground truth: disparity px = pixel value / S")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  args->size.add_to(sub);
  args->match.add_to(sub);
  sub->add_option("--repeat", args->repeat, "Timed runs of each matcher, count (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  sub->add_flag("--sgbm", args->sgbm,
                "Also run OpenCV StereoSGBM, key opencv_sgbm (off by default), configured as "
                "OpenCV's stereo_match sample does (P1 = 8 block^2, P2 = 32 block^2, prefilter "
                "cap 63, uniqueness 10, speckle 100/32, disp12MaxDiff 1) over the same range");
  sub->add_option("--sgbm-block", args->sgbm_block, "StereoSGBM block size (px, odd)")
      ->capture_default_str();
  sub->add_option("--sgbm-mode", args->sgbm_mode, "StereoSGBM mode: sgbm, hh, 3way or hh4")
      ->capture_default_str()
      ->check(CLI::IsMember({"sgbm", "hh", "3way", "hh4"}));
  sub->add_flag("--bm-border", args->bm_border,
                "Score svnav's map with StereoBM's invalid left border (the first min_disparity + "
                "num_disparities - 1 columns dropped), to separate the border policy from the "
                "matching (off by default)");
  sub->add_flag("--all-simd", args->all_simd,
                "Instead of the JSON line, print a Markdown table: svnav on every SIMD target this "
                "CPU supports and StereoBM, timed in the same rounds, at 64 disparities with a 9x9 "
                "window and at 176 with 7x7 (the other matcher options apply), and at "
                "svnav-drive's setting (176 disparities, 9x9, texture threshold 30)");
  return [args] { return run_stereo(*args); };
}

Runner add_reproject(CLI::App& root) {
  auto* sub = root.add_subcommand(
      "reproject", "Q reprojection speed and agreement against cv::reprojectImageTo3D");
  auto args = std::make_shared<ReprojectArgs>();
  sub->add_option("--left", args->left, "Left image (rectified)")->required();
  sub->add_option("--right", args->right, "Right image (rectified)")->required();
  args->size.add_to(sub);
  args->match.add_to(sub);
  sub->add_option("--rig", args->rig, "Stereo rig YAML for Q (default: an ideal rig)");
  sub->add_option("--focal-px", args->focal_px, "Ideal rig: focal length (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--baseline-m", args->baseline_m, "Ideal rig: baseline (m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-depth", args->max_depth_m, "Drop points beyond this depth (m, 0 = keep)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--colour", args->colour,
                "Also copy the left image's colour into the cloud (off by default)");
  sub->add_option("--repeat", args->repeat, "Timed runs of each, count (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  return [args] { return run_reproject(*args); };
}

}  // namespace svnav::bench
