// Calibration report: advice, human-readable summaries and JSON.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>
#include <vector>

#include "svnav/calibration.hpp"

namespace svnav {
namespace {

using Json = nlohmann::ordered_json;

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return buf;
}

// Grades shared by the summary and the advice, pixels.
constexpr double kGoodRmsPx = 0.5, kPoorRmsPx = 1.0;
constexpr double kGoodEpipolarPx = 0.3, kPoorEpipolarPx = 1.0;
constexpr int kFewPairs = 10;

const char* grade(double value, double good, double poor) {
  return value <= good ? "good" : (value <= poor ? "fair" : "poor");
}

Json coverage_json(const Coverage& c) {
  return Json{{"x", c.x}, {"y", c.y}, {"size", c.size}, {"skew", c.skew}};
}

Json misalignment_json(const VerticalMisalignment& m) {
  return Json{{"rms_px", m.rms_px},
              {"mean_px", m.mean_px},
              {"max_abs_px", m.max_abs_px},
              {"points", m.points}};
}

Json camera_json(const CameraQuality& q) {
  return Json{{"fx", q.fx},
              {"fy", q.fy},
              {"cx", q.cx},
              {"cy", q.cy},
              {"rms_px", q.rms_px},
              {"mono_rms_px", q.mono_rms_px},
              {"per_view_rms_px", q.per_view_rms_px},
              {"coverage", coverage_json(q.coverage)}};
}

std::string misalignment_line(const VerticalMisalignment& m) {
  return format("%.2f px RMS (mean %+.2f px, max %.2f px)", m.rms_px, m.mean_px, m.max_abs_px);
}

std::string decision_text(bool recommended, double rms, double threshold) {
  return recommended ? format("rectify (misalignment %.2f px >= %.2f px)", rms, threshold)
                     : format("rectification can be skipped (misalignment %.2f px < %.2f px)", rms,
                              threshold);
}

}  // namespace

std::vector<std::string> calibration_advice(const CalibrationReport& r) {
  std::vector<std::string> advice;
  if (r.rms_px > kPoorRmsPx) {
    advice.push_back(format(
        "reprojection RMS %.2f px is high: use a flat, rigid board, sharp images (good light, "
        "board held still) and check --board (inner corners) and --square",
        r.rms_px));
  }
  const double mono = std::max(r.left.mono_rms_px, r.right.mono_rms_px);
  if (mono > 0.0 && r.rms_px > 1.5 * mono && r.rms_px > kGoodRmsPx) {
    advice.push_back(format(
        "the cameras disagree (stereo RMS %.2f px, alone %.2f / %.2f px): they moved relative "
        "to each other during the capture, or the two images of a pair were not taken at the "
        "same instant; fix the mounts and hold the board still",
        r.rms_px, r.left.mono_rms_px, r.right.mono_rms_px));
  }
  if (r.epipolar_rms_px > kPoorEpipolarPx) {
    advice.push_back(
        format("rectified epipolar RMS %.2f px is high: rows will not match well; "
               "recalibrate with more, sharper pairs",
               r.epipolar_rms_px));
  }
  const Coverage& c = r.coverage;
  if (c.skew < 1.0)
    advice.push_back(
        format("tilt the board more (up to 45 degrees, left/right and up/down): "
               "skew coverage %.2f",
               c.skew));
  if (c.size < 1.0)
    advice.push_back(
        format("bring the board closer so it fills more of the image: size "
               "coverage %.2f",
               c.size));
  if (c.x < 1.0)
    advice.push_back(
        format("move the board to the left and right edges of the left image: x "
               "coverage %.2f",
               c.x));
  if (c.y < 1.0)
    advice.push_back(
        format("move the board to the top and bottom of the image: y coverage %.2f", c.y));
  if (r.pairs_used < kFewPairs)
    advice.push_back(
        format("capture more pairs: %d used; 15 to 40 varied pairs give a stable "
               "calibration",
               r.pairs_used));
  int not_found = 0, outliers = 0;
  for (const RejectedPair& p : r.rejected_pairs)
    (p.reason.rfind("outlier", 0) == 0 ? outliers : not_found) += 1;
  if (outliers > 0)
    advice.push_back(
        format("%d pair(s) dropped as outliers: look at them for motion blur, "
               "reflections or a bent board",
               outliers));
  if (not_found > 0)
    advice.push_back(
        format("the board was not found in %d pair(s): keep the whole board, with "
               "a white margin, inside both images",
               not_found));
  if (r.rectify != r.rectify_recommended) {
    advice.push_back(r.rectify ? "rectification is forced on although the pair is aligned "
                                 "(--rectify auto would skip it)"
                               : format("rectification is forced off although the pair is "
                                        "misaligned by %.2f px: expect poor matches",
                                        r.vertical_misalignment.rms_px));
  } else if (r.rectify && std::abs(r.vertical_misalignment.mean_px) > 2.0) {
    advice.push_back(
        format("one camera looks %.1f px higher than the other on average: align "
               "the mounts if you want to run without rectification",
               std::abs(r.vertical_misalignment.mean_px)));
  }
  return advice;
}

std::string calibration_summary(const CalibrationReport& r) {
  std::string s;
  s += format(
      "Calibrated from %d of %d pairs (board found in both images of %d), %dx%d images, "
      "%dx%d board.\n",
      r.pairs_used, r.pairs_total, r.pairs_detected, r.image_size.width, r.image_size.height,
      r.inner_corners.width, r.inner_corners.height);
  s += format("  stereo RMS       %6.3f px  %s\n", r.rms_px,
              grade(r.rms_px, kGoodRmsPx, kPoorRmsPx));
  s += format("  epipolar RMS     %6.3f px  %s (y difference of rectified corners)\n",
              r.epipolar_rms_px, grade(r.epipolar_rms_px, kGoodEpipolarPx, kPoorEpipolarPx));
  s += format("  baseline         %6.2f mm\n", r.baseline_m * 1000.0);
  const CameraQuality* cams[2] = {&r.left, &r.right};
  for (int i = 0; i < 2; ++i) {
    const CameraQuality& q = *cams[i];
    s += format("  %-5s  fx %.1f  fy %.1f  cx %.1f  cy %.1f px, RMS %.3f px (alone %.3f px)\n",
                i ? "right" : "left", q.fx, q.fy, q.cx, q.cy, q.rms_px, q.mono_rms_px);
  }
  s += format("  coverage (left)  x %.2f  y %.2f  size %.2f  skew %.2f  %s\n", r.coverage.x,
              r.coverage.y, r.coverage.size, r.coverage.skew,
              r.coverage.complete() ? "complete" : "incomplete");
  s += "  unrectified vertical misalignment " + misalignment_line(r.vertical_misalignment) + "\n";
  s += "  decision: " +
       decision_text(r.rectify_recommended, r.vertical_misalignment.rms_px,
                     r.skip_rectify_below_px) +
       "; stored rectify=" + (r.rectify ? "true" : "false") + "\n";
  for (const RejectedPair& p : r.rejected_pairs)
    s += "  not used: " + p.name + ": " + p.reason + "\n";
  const std::vector<std::string> advice = calibration_advice(r);
  if (advice.empty()) {
    s += "Good calibration: nothing to improve.\n";
  } else {
    s += "What to do next:\n";
    for (const std::string& a : advice) s += "  - " + a + "\n";
  }
  return s;
}

std::string rig_check_summary(const RigCheck& c) {
  std::string s;
  s += format("Checked the rig on %d of %d pairs (board found in both images).\n", c.pairs_detected,
              c.pairs_total);
  s += format("  epipolar RMS     %6.3f px  %s (as the rig's Rectifier maps the images: %s)\n",
              c.epipolar_rms_px, grade(c.epipolar_rms_px, kGoodEpipolarPx, kPoorEpipolarPx),
              c.rig_rectifies ? "rectified" : "pass-through");
  if (!c.rig_rectifies) s += format("  if rectified     %6.3f px\n", c.rectified_epipolar_rms_px);
  s += "  unrectified vertical misalignment " + misalignment_line(c.vertical_misalignment) + "\n";
  s += "  recommendation: " +
       decision_text(c.rectify_recommended, c.vertical_misalignment.rms_px,
                     c.skip_rectify_below_px) +
       "; the rig has rectify=" + (c.rig_rectifies ? "true" : "false") + "\n";
  for (const std::string& name : c.failed_pairs)
    s += "  board not found in both images: " + name + "\n";
  if (c.epipolar_rms_px > kPoorEpipolarPx)
    s += "What to do next:\n  - the rig no longer matches the cameras (moved or refocused?): "
         "recalibrate\n";
  else if (c.rig_rectifies != c.rectify_recommended)
    s += std::string("What to do next:\n  - ") +
         (c.rectify_recommended ? "the pair is misaligned: recalibrate (rectification needed)"
                                : "the pair is aligned: rectification could be skipped "
                                  "(recalibrate with --rectify auto)") +
         "\n";
  return s;
}

std::string calibration_report_json(const CalibrationReport& r) {
  Json rejected = Json::array();
  for (const RejectedPair& p : r.rejected_pairs)
    rejected.push_back(Json{{"name", p.name}, {"reason", p.reason}});
  Json j{{"pairs_total", r.pairs_total},
         {"pairs_detected", r.pairs_detected},
         {"pairs_used", r.pairs_used},
         {"rms_px", r.rms_px},
         {"per_view_rms_px", r.per_view_rms_px},
         {"epipolar_rms_px", r.epipolar_rms_px},
         {"baseline_m", r.baseline_m},
         {"left", camera_json(r.left)},
         {"right", camera_json(r.right)},
         {"coverage", coverage_json(r.coverage)},
         {"coverage_complete", r.coverage.complete()},
         {"vertical_misalignment_px", r.vertical_misalignment.rms_px},
         {"vertical_misalignment", misalignment_json(r.vertical_misalignment)},
         {"skip_rectify_below_px", r.skip_rectify_below_px},
         {"rectify_recommended", r.rectify_recommended},
         {"rectify", r.rectify},
         {"alpha", r.alpha},
         {"image_width", r.image_size.width},
         {"image_height", r.image_size.height},
         {"board", Json{{"columns", r.inner_corners.width}, {"rows", r.inner_corners.height}}},
         {"used_pairs", r.used_pairs},
         {"rejected_pairs", rejected},
         {"advice", calibration_advice(r)},
         {"seconds", r.seconds}};
  return j.dump(2) + "\n";
}

std::string rig_check_json(const RigCheck& c) {
  Json j{{"pairs_total", c.pairs_total},
         {"pairs_detected", c.pairs_detected},
         {"failed_pairs", c.failed_pairs},
         {"epipolar_rms_px", c.epipolar_rms_px},
         {"per_pair_epipolar_rms_px", c.per_pair_epipolar_rms_px},
         {"rectified_epipolar_rms_px", c.rectified_epipolar_rms_px},
         {"vertical_misalignment_px", c.vertical_misalignment.rms_px},
         {"vertical_misalignment", misalignment_json(c.vertical_misalignment)},
         {"rectify", c.rig_rectifies},
         {"skip_rectify_below_px", c.skip_rectify_below_px},
         {"rectify_recommended", c.rectify_recommended},
         {"seconds", c.seconds}};
  return j.dump(2) + "\n";
}

}  // namespace svnav
