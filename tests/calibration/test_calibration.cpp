#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>

#include <cmath>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"
#include "synthetic_board.hpp"
#include "test_util.hpp"

using namespace svnav;

namespace {

// Synthetic pairs of `rig` with `n` random board poses.
DetectedViews synthetic_views(const StereoRig& rig, cv::Size inner, double square, int n,
                              unsigned seed = 7) {
  ChessboardParams board;
  board.inner_corners = inner;
  board.square_m = square;
  ChessboardDetector detector(board);
  DetectedViews out;
  out.image_size = rig.image_size;
  const auto poses = test::random_poses(rig, inner, square, n, 35.0, seed);
  for (size_t i = 0; i < poses.size(); ++i) {
    std::vector<cv::Point2f> tl, tr;
    const cv::Mat l = test::render_board(rig.K1, rig.image_size, inner, square, poses[i], tl, 0.6,
                                         2.0, static_cast<unsigned>(2 * i + 1));
    const cv::Mat r = test::render_board(rig.K2, rig.image_size, inner, square,
                                         test::to_right_camera(rig, poses[i]), tr, 0.6, 2.0,
                                         static_cast<unsigned>(2 * i + 2));
    StereoView v;
    v.name = "synthetic " + std::to_string(i);
    detect_stereo_view(detector, l, r, v);
    out.views.push_back(v);
  }
  return out;
}

}  // namespace

TEST_CASE("calibration of the 13 OpenCV pairs", "[calibration]") {
  SECTION("OpenCV pairs: all 13 used, stereo RMS and epipolar RMS within the targets") {
    const StereoCalibration& c = test::opencv_calibration();
    const CalibrationReport& r = c.report;
    CHECK(r.pairs_total == 13);
    CHECK(r.pairs_detected == 13);
    CHECK(r.pairs_used == 13);
    CHECK(r.rejected_pairs.empty());
    CHECK(r.rms_px <= 0.45);           // OpenCV's stereo_calib sample: 0.634
    CHECK(r.epipolar_rms_px <= 0.22);  // ROS camera_calibration: 0.72 mean
    // Plausible geometry: ~83 mm baseline along -x, focal ~535 px for both cameras.
    CHECK(r.baseline_m == Approx(0.083).margin(0.002));
    CHECK(c.rig.T.at<double>(0) < -0.08);
    CHECK(r.left.fx == Approx(535).margin(10));
    CHECK(r.right.fy == Approx(535).margin(10));
    CHECK(r.left.per_view_rms_px.size() == 13);
    CHECK(r.left.rms_px <= 0.45);
    CHECK(r.right.rms_px <= 0.45);
    CHECK(r.left.mono_rms_px <= r.left.rms_px + 1e-9);  // the joint fit cannot beat the mono one
    // Those cameras are 13 px apart vertically: rectification is needed.
    CHECK(r.vertical_misalignment.rms_px > 5.0);
    CHECK(r.rectify_recommended);
    CHECK(r.rectify);
    CHECK(c.rig.rectify);
    CHECK(c.rig.baseline_m == r.baseline_m);
    CHECK_NOTHROW(c.rig.validate());
    // Coverage as ROS computes it: the set lacks vertical spread.
    CHECK(r.coverage.x == Approx(1.0));
    CHECK(r.coverage.y < 1.0);
    CHECK(r.coverage.skew == Approx(1.0));
  }
  SECTION("Q reprojection of a rectified corner pair agrees with triangulation") {
    const StereoCalibration& c = test::opencv_calibration();
    const StereoRig& rig = c.rig;
    const DetectedViews d = test::opencv_views();
    std::vector<cv::Point2f> l, r;
    rectify_points(rig, false, d.views[4].left_px, l);
    rectify_points(rig, true, d.views[4].right_px, r);
    for (size_t k : {size_t{0}, size_t{26}, size_t{53}}) {
      const double disparity = l[k].x - r[k].x;
      REQUIRE(disparity > 0.0);
      const cv::Mat h = rig.Q * (cv::Mat_<double>(4, 1) << l[k].x, l[k].y, disparity, 1.0);
      const cv::Point3d q(h.at<double>(0) / h.at<double>(3), h.at<double>(1) / h.at<double>(3),
                          h.at<double>(2) / h.at<double>(3));
      cv::Mat X;
      cv::triangulatePoints(rig.P1, rig.P2, std::vector<cv::Point2f>{l[k]},
                            std::vector<cv::Point2f>{r[k]}, X);
      X.convertTo(X, CV_64F);
      const cv::Point3d t(X.at<double>(0) / X.at<double>(3), X.at<double>(1) / X.at<double>(3),
                          X.at<double>(2) / X.at<double>(3));
      // Triangulation uses the mean row; Q the left row: they differ by the epipolar error only.
      CHECK(q.z == Approx(t.z).epsilon(1e-3));
      CHECK(q.x == Approx(t.x).margin(1e-3));
      CHECK(q.y == Approx(t.y).margin(2e-3));
      CHECK(q.z == Approx(depth_from_disparity(rig.focal_px(), rig.baseline_m, disparity)));
      CHECK(q.z > 0.2);
      CHECK(q.z < 1.0);
    }
  }
  SECTION("a calibrated rig survives the YAML round trip") {
    StereoCalibration c = test::opencv_calibration();
    c.rig.T_robot_cam = camera_mount(0.25, 0.1, 0.12);
    const std::string path = test::fresh_dir("roundtrip") + "/rig.yaml";
    save_stereo_rig(c.rig, path);
    const StereoRig back = load_stereo_rig(path);
    const std::vector<std::pair<const cv::Mat*, const cv::Mat*>> fields = {
        {&c.rig.K1, &back.K1}, {&c.rig.D1, &back.D1}, {&c.rig.K2, &back.K2}, {&c.rig.D2, &back.D2},
        {&c.rig.R, &back.R},   {&c.rig.T, &back.T},   {&c.rig.E, &back.E},   {&c.rig.F, &back.F},
        {&c.rig.R1, &back.R1}, {&c.rig.R2, &back.R2}, {&c.rig.P1, &back.P1}, {&c.rig.P2, &back.P2},
        {&c.rig.Q, &back.Q}};
    for (const auto& [a, b] : fields)
      CHECK(cv::norm(*a, *b, cv::NORM_INF) <= 1e-12 * std::max(1.0, cv::norm(*a, cv::NORM_INF)));
    CHECK(back.baseline_m == Approx(c.rig.baseline_m).epsilon(1e-15));
    CHECK(back.rectify == c.rig.rectify);
    CHECK(back.T_robot_cam.isApprox(c.rig.T_robot_cam, 1e-12));
  }
  SECTION("check_stereo_rig reproduces the calibration's epipolar error") {
    const DetectedViews& d = test::opencv_views();
    const StereoCalibration& c = test::opencv_calibration();
    const RigCheck check = check_stereo_rig(c.rig, d.views, d.image_size);
    CHECK(check.pairs_detected == 13);
    CHECK(check.epipolar_rms_px == Approx(c.report.epipolar_rms_px).epsilon(1e-6));
    CHECK(check.rectified_epipolar_rms_px == Approx(c.report.epipolar_rms_px).epsilon(1e-6));
    CHECK(check.vertical_misalignment.rms_px == Approx(c.report.vertical_misalignment.rms_px));
    CHECK(check.rectify_recommended);
    CHECK(check.per_pair_epipolar_rms_px.size() == 13);

    // A pass-through rig on these misaligned cameras: the output rows disagree by ~13 px.
    StereoRig ideal = StereoRig::ideal({640, 480}, 535.0, 0.083);
    const RigCheck raw = check_stereo_rig(ideal, d.views, d.image_size);
    CHECK(raw.epipolar_rms_px == Approx(raw.vertical_misalignment.rms_px));
    CHECK(raw.epipolar_rms_px > 5.0);
    CHECK_FALSE(raw.rig_rectifies);
    CHECK_THAT(rig_check_summary(raw), Catch::Contains("recalibrate"));

    CHECK_THROWS_WITH(check_stereo_rig(c.rig, d.views, {320, 240}),
                      Catch::Contains("calibrated for 640x480"));
    std::vector<StereoView> none(2);
    CHECK_THROWS_WITH(check_stereo_rig(c.rig, none, d.image_size), Catch::Contains("none of"));
  }
  SECTION("report JSON carries every documented key") {
    StereoCalibration c = test::opencv_calibration();
    c.report.seconds = 0.75;
    const auto j = nlohmann::json::parse(calibration_report_json(c.report));
    for (const char* key :
         {"pairs_detected", "pairs_used", "rms_px", "epipolar_rms_px", "baseline_m", "left",
          "right", "coverage", "vertical_misalignment_px", "rectify", "seconds"})
      CHECK(j.contains(key));
    for (const char* side : {"left", "right"}) {
      for (const char* key : {"fx", "fy", "cx", "cy", "rms_px", "per_view_rms_px", "coverage"})
        CHECK(j[side].contains(key));
      for (const char* key : {"x", "y", "size", "skew"}) CHECK(j[side]["coverage"].contains(key));
    }
    for (const char* key : {"x", "y", "size", "skew"}) CHECK(j["coverage"].contains(key));
    CHECK(j["pairs_used"] == 13);
    CHECK(j["rms_px"].get<double>() == Approx(c.report.rms_px));
    CHECK(j["left"]["per_view_rms_px"].size() == 13);
    CHECK(j["rectify"] == true);
    CHECK(j["seconds"].get<double>() == Approx(0.75));
    CHECK(j["vertical_misalignment_px"].get<double>() ==
          Approx(c.report.vertical_misalignment.rms_px));
    const auto k = nlohmann::json::parse(
        rig_check_json(check_stereo_rig(c.rig, test::opencv_views().views, {640, 480})));
    for (const char* key :
         {"pairs_detected", "epipolar_rms_px", "vertical_misalignment_px", "rectify"})
      CHECK(k.contains(key));
  }
  SECTION("alpha 1 keeps every source pixel and lowers the rectified focal length") {
    const DetectedViews d = test::opencv_views();
    CalibrationParams zoomed, full;
    zoomed.alpha = 0.0;
    full.alpha = 1.0;
    const StereoRig a = calibrate_stereo(d.views, d.image_size, ChessboardParams{}, zoomed).rig;
    const StereoRig b = calibrate_stereo(d.views, d.image_size, ChessboardParams{}, full).rig;
    CHECK(b.focal_px() < a.focal_px());
    // The alpha = 1 rectification maps the raw image corners inside the output image.
    std::vector<cv::Point2f> corners = {{0, 0}, {639, 0}, {0, 479}, {639, 479}}, out;
    rectify_points(b, false, corners, out);
    for (const cv::Point2f& p : out) {
      CHECK(p.x > -1.0f);
      CHECK(p.x < 641.0f);
    }
  }
  SECTION("an outlier pair is dropped and the rest recalibrated") {
    DetectedViews d = test::opencv_views();
    // Corrupt pair 3: the right board's corners shifted as if the board moved between exposures.
    for (cv::Point2f& p : d.views[3].right_px) p += cv::Point2f(0.0f, 4.0f + 0.05f * p.x);
    const StereoCalibration c = calibrate_stereo(d.views, d.image_size, ChessboardParams{});
    CHECK(c.report.pairs_detected == 13);
    CHECK(c.report.pairs_used == 12);
    REQUIRE(c.report.rejected_pairs.size() == 1);
    CHECK(c.report.rejected_pairs[0].name == d.views[3].name);
    CHECK_THAT(c.report.rejected_pairs[0].reason, Catch::StartsWith("outlier"));
    CHECK(c.report.rms_px <= 0.45);

    CalibrationParams keep;
    keep.outlier_factor = 0.0;
    CHECK(calibrate_stereo(d.views, d.image_size, ChessboardParams{}, keep).report.pairs_used ==
          13);
  }
}

TEST_CASE("calibration of synthetic rigs with known geometry", "[calibration]") {
  SECTION("synthetic ideal rig: recovers focal length and baseline and skips rectification") {
    const StereoRig truth = StereoRig::ideal({640, 480}, 560.0, 0.063);
    const DetectedViews d = synthetic_views(truth, {9, 6}, 0.025, 10);
    REQUIRE(d.views.size() == 10);
    const StereoCalibration c = calibrate_stereo(d.views, d.image_size, ChessboardParams{});
    const CalibrationReport& r = c.report;
    CHECK(r.pairs_used == 10);
    CHECK(r.rms_px < 0.1);
    CHECK(r.epipolar_rms_px < 0.05);
    CHECK(r.baseline_m == Approx(0.063).epsilon(0.01));
    CHECK(r.left.fx == Approx(560.0).epsilon(0.01));
    CHECK(r.right.fy == Approx(560.0).epsilon(0.01));
    CHECK(r.vertical_misalignment.rms_px < 0.2);
    CHECK_FALSE(r.rectify_recommended);
    CHECK_FALSE(c.rig.rectify);
    // Pass-through rig: P1/P2/Q describe the raw images, so Q turns a raw disparity into depth.
    CHECK(cv::norm(c.rig.R1, cv::Mat::eye(3, 3, CV_64F)) == 0.0);
    CHECK(c.rig.focal_px() == Approx(560.0).epsilon(0.01));
    const cv::Point3d p(0.05, -0.02, 0.6);
    const double xl = 560.0 * p.x / p.z + 319.5, y = 560.0 * p.y / p.z + 239.5;
    const double xr = 560.0 * (p.x - 0.063) / p.z + 319.5;
    const cv::Mat h = c.rig.Q * (cv::Mat_<double>(4, 1) << xl, y, xl - xr, 1.0);
    CHECK(h.at<double>(2) / h.at<double>(3) == Approx(p.z).epsilon(0.02));
    CHECK(h.at<double>(0) / h.at<double>(3) == Approx(p.x).margin(0.003));

    // Forcing rectification keeps the stereoRectify result instead.
    CalibrationParams always;
    always.rectify = RectifyPolicy::kAlways;
    const StereoCalibration forced =
        calibrate_stereo(d.views, d.image_size, ChessboardParams{}, always);
    CHECK(forced.rig.rectify);
    CHECK(forced.report.rectify != forced.report.rectify_recommended);
  }
  SECTION("synthetic rig of another size, board and misalignment") {
    // 800x600, 7x5 board of 30 mm, right camera rolled by 1 degree and 2 mm lower.
    StereoRig truth = StereoRig::ideal({800, 600}, 700.0, 0.08);
    cv::Mat roll;
    cv::Rodrigues(cv::Vec3d(0.0, 0.0, 1.0 * kPi / 180.0), roll);
    truth.R = roll;
    truth.T = (cv::Mat_<double>(3, 1) << -0.08, -0.002, 0.0);
    ChessboardParams board;
    board.inner_corners = {7, 5};
    board.square_m = 0.03;
    const DetectedViews d = synthetic_views(truth, board.inner_corners, board.square_m, 10, 11);
    const StereoCalibration c = calibrate_stereo(d.views, d.image_size, board);
    CHECK(c.report.pairs_used == 10);
    CHECK(c.report.baseline_m == Approx(std::hypot(0.08, 0.002)).epsilon(0.01));
    CHECK(c.report.left.fx == Approx(700.0).epsilon(0.01));
    CHECK(c.report.epipolar_rms_px < 0.05);
    CHECK(c.report.vertical_misalignment.rms_px > 1.0);  // roll + offset: must rectify
    CHECK(c.rig.rectify);
    CHECK(c.rig.image_size == cv::Size(800, 600));
  }
}

TEST_CASE("calibration bad arguments and report advice", "[calibration][badarg]") {
  SECTION("fewer than 3 pairs with the board: the error names the pairs that failed") {
    DetectedViews d = test::opencv_views();
    d.views.resize(4);
    d.views[0].left_px.clear();
    d.views[2].right_px.clear();
    CHECK_THROWS_WITH(
        calibrate_stereo(d.views, d.image_size, ChessboardParams{}),
        Catch::Contains("only 2 of 4 pairs") && Catch::Contains("at least 3") &&
            Catch::Contains("left01.jpg / right01.jpg: board not found in the left image") &&
            Catch::Contains("left03.jpg / right03.jpg: board not found in the right image"));
    CHECK_THROWS_AS(calibrate_stereo({}, {640, 480}, ChessboardParams{}), Error);
  }
  SECTION("CalibrationParams.validate names the broken field") {
    CalibrationParams p;
    CHECK_NOTHROW(p.validate());
    p.radial_coefficients = 4;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.radial_coefficients"));
    p = {};
    p.alpha = 1.5;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.alpha"));
    p = {};
    p.skip_rectify_below_px = -1;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.skip_rectify_below_px"));
    p = {};
    p.min_pairs = 2;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.min_pairs"));
    p = {};
    p.outlier_factor = 0.5;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.outlier_factor"));
    p = {};
    p.outlier_min_px = -0.1;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CalibrationParams.outlier_min_px"));
    const DetectedViews d = test::opencv_views();
    CalibrationParams bad;
    bad.alpha = 2.0;
    CHECK_THROWS_AS(calibrate_stereo(d.views, d.image_size, ChessboardParams{}, bad), Error);
  }
  SECTION("advice names what to improve") {
    CalibrationReport r;
    r.pairs_used = 20;
    r.pairs_total = 20;
    r.rms_px = 0.3;
    r.epipolar_rms_px = 0.1;
    r.coverage = {1.0, 1.0, 1.0, 0.3};
    r.rectify = r.rectify_recommended = true;
    auto advice = calibration_advice(r);
    REQUIRE(advice.size() == 1);
    CHECK(advice[0] ==
          "tilt the board more (up to 45 degrees, left/right and up/down): skew "
          "coverage 0.30");
    r.coverage = {1.0, 1.0, 1.0, 1.0};
    CHECK(calibration_advice(r).empty());
    CHECK_THAT(calibration_summary(r), Catch::Contains("nothing to improve"));
    r.rms_px = 1.7;
    r.left.mono_rms_px = r.right.mono_rms_px = 0.4;
    r.pairs_used = 5;
    advice = calibration_advice(r);
    CHECK_THAT(advice.at(0), Catch::Contains("reprojection RMS 1.70 px is high"));
    CHECK_THAT(advice.at(1), Catch::Contains("the cameras disagree"));
    CHECK_THAT(advice.back(), Catch::Contains("capture more pairs: 5 used"));
    r.rectify = false;
    r.vertical_misalignment.rms_px = 3.0;
    CHECK_THAT(calibration_advice(r).back(), Catch::Contains("forced off"));
  }
}
