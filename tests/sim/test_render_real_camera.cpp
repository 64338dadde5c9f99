// The real-camera model of the renderer: per-camera gain, vignetting, defocus, signal-dependent
// noise, MJPG, and real_camera()'s draws.
#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

#include "sim_test_util.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

/// The cameras 0.15 m in front of a plain, fronto-parallel face of grey `level` (RGB) that fills
/// the whole view, in a world of `lighting`: the ideal image is one uniform colour.
World wall_world(int level = 120, const std::string& lighting = "1.0") {
  const std::string c = std::to_string(level);
  return test::square_room(6.0,
                           "lighting: " + lighting +
                               "\nboxes:\n"
                               "  - {name: wall, center_m: [1.30, 3.0], size_m: [0.1, 3.0, 2.0],\n"
                               "     surface: {texture: plain, color: [" +
                               c + ", " + c + ", " + c + "]}}\n",
                           "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}");
}

/// The camera without any of the old defaults' effects (no noise).
SimCameraParams clean_camera() {
  SimCameraParams c;
  c.noise_sigma = 0.0;
  return c;
}

double mean_grey(const cv::Mat& grey, const cv::Rect& r) {
  return cv::mean(grey(r))[0];
}

/// Standard deviation of the x-Sobel response (3x3, clamped to +-31 as the matcher's
/// prefilter) over the whole image.
double sobel_sd(const cv::Mat& grey) {
  cv::Mat dx;
  cv::Sobel(grey, dx, CV_32F, 1, 0, 3);
  cv::Mat clamped = cv::min(cv::max(dx, -31.0), 31.0);
  cv::Scalar mean, sd;
  cv::meanStdDev(clamped, mean, sd);
  return sd[0];
}

}  // namespace

TEST_CASE("real camera: the default camera has every sensor effect off", "[render][real]") {
  const SimCameraParams c;
  CHECK(c.sensor_left.ideal());
  CHECK(c.sensor_right.ideal());
  CHECK(c.jpeg_quality == 0);
  CHECK_FALSE(c.real_materials);
  CHECK(c.ideal());
}

TEST_CASE("real camera: real_camera draws a rig within the stated ranges, per seed",
          "[render][real]") {
  const SimCameraParams base;
  const SimCameraParams a = real_camera(base, 11), b = real_camera(base, 11);
  const SimCameraParams other = real_camera(base, 12);
  CHECK(a.sensor_left.gain == b.sensor_left.gain);
  CHECK(a.distortion_right == b.distortion_right);
  CHECK(a.right_rotation_deg == b.right_rotation_deg);
  CHECK(a.sensor_left.gain != other.sensor_left.gain);
  CHECK(a.right_rotation_deg != other.right_rotation_deg);
  CHECK(a.real_materials);
  CHECK(a.jpeg_quality > 0);
  CHECK(a.noise_sigma == 0.0);
  CHECK_FALSE(a.ideal());
  // Geometry of the base is kept.
  CHECK(a.focal_px == base.focal_px);
  CHECK(a.baseline_m == base.baseline_m);
  CHECK(a.height_m == base.height_m);
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    const SimCameraParams c = real_camera(base, seed);
    INFO("seed " << seed);
    CHECK_NOTHROW(c.validate());
    const double ratio = c.sensor_right.gain / c.sensor_left.gain;
    CHECK(std::abs(ratio - 1.0) <= 0.1);
    for (const auto* d : {&c.distortion_left, &c.distortion_right}) {
      CHECK((*d)[0] >= -0.3);
      CHECK((*d)[0] <= -0.1);
    }
    CHECK(c.right_rotation_deg.cwiseAbs().maxCoeff() <= 0.5);
    for (const SimSensorParams* s : {&c.sensor_left, &c.sensor_right}) {
      CHECK(s->vignetting > 0.0);
      CHECK(s->defocus_sigma_px > 0.0);
      CHECK(s->read_noise > 0.0);
      CHECK(s->shot_noise > 0.0);
    }
  }
}

TEST_CASE("real camera: bad sensor parameters are refused by name", "[render][real]") {
  SimCameraParams c;
  c.sensor_right.vignetting = 0.9;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("sensor_right.vignetting"));
  c = SimCameraParams{};
  c.sensor_left.gain = 3.0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("sensor_left.gain"));
  c = SimCameraParams{};
  c.jpeg_quality = 101;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("jpeg_quality"));
  c = SimCameraParams{};
  c.sensor_left.shot_noise = -1.0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("shot_noise"));
}

TEST_CASE("real camera: left and right mean brightness differ by the drawn gains",
          "[render][real]") {
  for (uint64_t seed : {3, 4, 5}) {
    SimCameraParams c = real_camera(SimCameraParams{}, seed);
    c.real_materials = false;  // a perfectly uniform face: only the cameras change it
    StereoRenderer renderer(wall_world(), c, 1);
    StereoRender r;
    renderer.render({1.0, 3.0, 0.0}, {}, 1000, r);
    // The image centre: vignetting there is below 0.3 % (rho^2 < 0.008).
    const cv::Rect centre(300, 220, 40, 40);
    const double ratio = mean_grey(r.right_grey, centre) / mean_grey(r.left_grey, centre);
    const double drawn = c.sensor_right.gain / c.sensor_left.gain;
    INFO("seed " << seed << " drawn " << drawn << " measured " << ratio);
    CHECK(ratio == Approx(drawn).margin(0.006));
  }
}

TEST_CASE("real camera: vignetting darkens the corners by the set amount", "[render][real]") {
  SimCameraParams c = clean_camera();
  StereoRender flat, dark;
  {
    StereoRenderer renderer(wall_world(), c, 1);
    renderer.render({1.0, 3.0, 0.0}, {}, 0, flat);
  }
  c.sensor_left.vignetting = 0.3;
  StereoRenderer renderer(wall_world(), c, 1);
  renderer.render({1.0, 3.0, 0.0}, {}, 0, dark);
  const cv::Rect centre(310, 230, 20, 20), corner(0, 0, 6, 6);
  // Without vignetting the face is uniform.
  CHECK(mean_grey(flat.left_grey, corner) == Approx(mean_grey(flat.left_grey, centre)).margin(1));
  const double measured =
      1.0 - mean_grey(dark.left_grey, corner) / mean_grey(dark.left_grey, centre);
  // rho^2 of the 6x6 corner block is 0.98 on average: expected loss 0.3 * 0.98.
  CHECK(measured == Approx(0.3 * 0.98).margin(0.01));
  // The right camera keeps its own (zero) vignetting.
  CHECK(mean_grey(dark.right_grey, corner) ==
        Approx(mean_grey(flat.right_grey, corner)).margin(0.5));
}

TEST_CASE("real camera: noise variance grows with brightness (shot + read noise)",
          "[render][real]") {
  SimCameraParams c = clean_camera();
  c.sensor_left.read_noise = 1.2;
  c.sensor_left.shot_noise = 0.04;
  auto variance = [&](int level, double& mean) {
    StereoRenderer renderer(wall_world(level), c, 5);
    StereoRender a, b;
    renderer.render({1.0, 3.0, 0.0}, {}, 1000, a);
    renderer.render({1.0, 3.0, 0.0}, {}, 2000, b);
    cv::Mat ga, gb;  // one colour channel: the noise is per channel
    cv::extractChannel(a.left_bgr, ga, 1);
    cv::extractChannel(b.left_bgr, gb, 1);
    const cv::Rect roi(200, 140, 240, 200);
    cv::Mat diff;
    cv::subtract(ga(roi), gb(roi), diff, cv::noArray(), CV_32F);
    cv::Scalar m, sd;
    cv::meanStdDev(diff, m, sd);
    mean = cv::mean(ga(roi))[0];
    return sd[0] * sd[0] / 2.0;  // two independent draws
  };
  double dark_level = 0, bright_level = 0;
  const double dark = variance(40, dark_level), bright = variance(200, bright_level);
  INFO("dark " << dark_level << ": " << dark << ", bright " << bright_level << ": " << bright);
  CHECK(bright > 2.0 * dark);
  CHECK(dark == Approx(1.2 * 1.2 + 0.04 * dark_level).epsilon(0.15));
  CHECK(bright == Approx(1.2 * 1.2 + 0.04 * bright_level).epsilon(0.15));
}

TEST_CASE("real camera: MJPG is cv::imencode/imdecode of the uncompressed image",
          "[render][real]") {
  SimCameraParams c = real_camera(SimCameraParams{}, 21);
  c.jpeg_quality = 0;
  StereoRenderer raw(test::square_room(6.0), c, 3);
  c.jpeg_quality = 80;
  StereoRenderer jpeg(test::square_room(6.0), c, 3);
  StereoRender a, b;
  raw.render({1.0, 1.0, 0.5}, {}, 1000, a);
  jpeg.render({1.0, 1.0, 0.5}, {}, 1000, b);
  CHECK(cv::norm(a.left_bgr, b.left_bgr, cv::NORM_L1) / a.left_bgr.total() > 0.3);
  std::vector<uchar> buf;
  cv::imencode(".jpg", a.left_bgr, buf, {cv::IMWRITE_JPEG_QUALITY, 80});
  const cv::Mat decoded = cv::imdecode(buf, cv::IMREAD_COLOR);
  CHECK(cv::norm(decoded, b.left_bgr, cv::NORM_INF) == 0);
  cv::Mat grey;
  cv::cvtColor(b.right_bgr, grey, cv::COLOR_BGR2GRAY);
  CHECK(cv::norm(grey, b.right_grey, cv::NORM_INF) == 0);  // grey from the compressed image
}

TEST_CASE("real camera: defocus removes fine detail", "[render][real]") {
  SimCameraParams c = clean_camera();
  StereoRender sharp, soft;
  {
    StereoRenderer renderer(test::square_room(6.0), c, 3);
    renderer.render({1.0, 1.0, 0.5}, {}, 0, sharp);
  }
  c.sensor_left.defocus_sigma_px = 0.8;
  StereoRenderer renderer(test::square_room(6.0), c, 3);
  renderer.render({1.0, 1.0, 0.5}, {}, 0, soft);
  CHECK(sobel_sd(soft.left_grey) < 0.9 * sobel_sd(sharp.left_grey));
  CHECK(cv::norm(soft.right_grey, sharp.right_grey, cv::NORM_INF) == 0);  // right unchanged
  // The mean is kept (a blur, not a darkening).
  CHECK(cv::mean(soft.left_grey)[0] == Approx(cv::mean(sharp.left_grey)[0]).margin(0.5));
}

TEST_CASE("real camera: a pair depends only on seed, pose and stamp", "[render][real]") {
  const SimCameraParams c = real_camera(SimCameraParams{}, 8);
  StereoRenderer r1(test::square_room(6.0), c, 4), r2(test::square_room(6.0), c, 4);
  StereoRender a, b, d;
  r1.render({1.0, 1.0, 0.5}, {}, 1000, a);
  r2.render({1.0, 1.0, 0.5}, {}, 1000, b);
  r1.render({1.0, 1.0, 0.5}, {}, 2000, d);
  CHECK(cv::norm(a.left_bgr, b.left_bgr, cv::NORM_INF) == 0);
  CHECK(cv::norm(a.right_grey, b.right_grey, cv::NORM_INF) == 0);
  CHECK(cv::norm(a.left_bgr, d.left_bgr, cv::NORM_INF) > 0);  // new stamp: new noise
  // Rendering again after another pair gives the same pair (no state leaks between frames).
  r1.render({1.0, 1.0, 0.5}, {}, 1000, d);
  CHECK(cv::norm(a.left_bgr, d.left_bgr, cv::NORM_INF) == 0);
}

TEST_CASE("real camera: apply_sensor gives any image the sensor model", "[render][real]") {
  SimSensorParams s;
  s.gain = 1.1;
  s.read_noise = 2.0;
  s.shot_noise = 0.05;
  cv::Mat grey(200, 300, CV_8UC1, cv::Scalar(100)), again = grey.clone();
  apply_sensor(s, 0, 5, grey);
  apply_sensor(s, 0, 5, again);
  CHECK(cv::norm(grey, again, cv::NORM_INF) == 0);  // deterministic per seed
  cv::Scalar mean, sd;
  cv::meanStdDev(grey(cv::Rect(130, 80, 40, 40)), mean, sd);
  CHECK(mean[0] == Approx(110.0).margin(0.5));
  CHECK(sd[0] * sd[0] == Approx(4.0 + 0.05 * 110.0).epsilon(0.15));
  // Vignetting and JPEG; a grey image stays grey.
  SimSensorParams v;
  v.vignetting = 0.4;
  cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(200));
  apply_sensor(v, 80, 1, flat);
  REQUIRE(flat.type() == CV_8UC1);
  const double corner = cv::mean(flat(cv::Rect(0, 0, 4, 4)))[0];
  const double centre = cv::mean(flat(cv::Rect(150, 110, 20, 20)))[0];
  CHECK(1.0 - corner / centre == Approx(0.4 * 0.985).margin(0.02));
  cv::Mat bad(10, 10, CV_16UC1);
  CHECK_THROWS_WITH(apply_sensor(v, 0, 1, bad), Catch::Contains("CV_8UC1 or CV_8UC3"));
}

TEST_CASE("real camera: auto exposure brightens a dim room and makes it noisier",
          "[render][real]") {
  SimCameraParams c = clean_camera();
  c.sensor_left.read_noise = 1.5;
  c.sensor_left.shot_noise = 0.05;
  auto stats = [&](const std::string& lighting, bool ae, double& variance) {
    c.auto_exposure = ae;
    StereoRenderer renderer(wall_world(150, lighting), c, 5);
    StereoRender a, b;
    renderer.render({1.0, 3.0, 0.0}, {}, 1000, a);
    renderer.render({1.0, 3.0, 0.0}, {}, 2000, b);
    const cv::Rect roi(200, 140, 240, 200);
    cv::Mat diff;
    cv::subtract(a.left_grey(roi), b.left_grey(roi), diff, cv::noArray(), CV_32F);
    cv::Scalar m, sd;
    cv::meanStdDev(diff, m, sd);
    variance = sd[0] * sd[0] / 2.0;
    return mean_grey(a.left_grey, roi);
  };
  double lit_var = 0, dim_var = 0, dim_ae_var = 0;
  const double lit = stats("1.0", false, lit_var);
  const double dim = stats("0.3", false, dim_var);
  const double dim_ae = stats("0.3", true, dim_ae_var);
  INFO("lit " << lit << " (" << lit_var << "), dim " << dim << " (" << dim_var
              << "), dim with auto exposure " << dim_ae << " (" << dim_ae_var << ")");
  CHECK(dim < 0.4 * lit);
  CHECK(dim_ae == Approx(lit).epsilon(0.03));
  CHECK(dim_ae_var > 2.0 * lit_var);  // gain 3.3: the noise is amplified with the signal
  CHECK(real_camera(SimCameraParams{}, 1).auto_exposure);
}
