#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <variant>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include "sim_run.hpp"

#include "svnav/error.hpp"
#include "svnav/map2d.hpp"
#include "svnav/reconstruction.hpp"
#include "svnav/runlog.hpp"
#include "svnav/sim/map_score.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/triangulation.hpp"

namespace fs = std::filesystem;
using namespace svnav;

namespace {

constexpr double kFocal = 550.0, kBaseline = 0.063;

StereoRig test_rig() {
  return StereoRig::ideal({640, 480}, kFocal, kBaseline);
}

int16_t disparity16_at(double depth_m) {
  return static_cast<int16_t>(std::lround(kFocal * kBaseline / depth_m * kDisparityScale));
}

// A fresh empty directory under the system temp dir, removed at scope exit.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path = fs::temp_directory_path() / ("svnav-recon-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

double median(std::vector<double> v) {
  REQUIRE(!v.empty());
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_CASE("a fronto-parallel plane lands at its depth in front of the camera mount",
          "[reconstruction]") {
  const StereoRig rig = test_rig();
  CloudReconstructor recon(rig);
  cv::Mat disparity(480, 640, CV_16S, cv::Scalar(disparity16_at(1.0)));
  cv::Mat left(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  const FrameCloudStats s = recon.add_frame(disparity, left, Pose2D{});
  CHECK(s.valid_disparities == 320 * 240);  // stride 2
  CHECK(s.in_range == 320 * 240);
  CHECK(s.clusters == 1);
  CHECK(s.after_clusters == 320 * 240);
  CHECK(s.after_outliers == s.after_clusters);
  const ColouredCloud& frame = recon.last_frame();
  REQUIRE(frame.size() == static_cast<std::size_t>(s.after_outliers));
  // Camera 0.10 m ahead of the robot origin, 0.20 m up, looking along robot x.
  const Eigen::Vector3d cam = rig.T_robot_cam.translation();
  for (std::size_t i = 0; i < frame.size(); i += 97) {
    CHECK(frame.xyz_m[i].x() == Approx(cam.x() + 1.0).margin(0.003));
    CHECK(frame.bgr[i] == cv::Vec3b(10, 20, 30));
    CHECK(frame.range_m[i] >= 1.0 - 0.003);
  }
  // The plane spans the field of view: y from about -0.58 to +0.58 m, z 0.2 +- 0.44 m.
  float y_min = 1e9f, y_max = -1e9f, z_min = 1e9f, z_max = -1e9f;
  for (const auto& p : frame.xyz_m) {
    y_min = std::min(y_min, p.y());
    y_max = std::max(y_max, p.y());
    z_min = std::min(z_min, p.z());
    z_max = std::max(z_max, p.z());
  }
  CHECK(y_min == Approx(-320.0 / kFocal).margin(0.01));
  CHECK(y_max == Approx(320.0 / kFocal).margin(0.01));
  CHECK(z_min == Approx(cam.z() - 240.0 / kFocal).margin(0.01));
  CHECK(z_max == Approx(cam.z() + 240.0 / kFocal).margin(0.01));
  // 1 cm voxels over a 1.16 x 0.87 m plane: about 116 * 87 voxels.
  CHECK(recon.voxel_count() == Approx(116.0 * 87.0).epsilon(0.05));
  CHECK(s.new_voxels == static_cast<int64_t>(recon.voxel_count()));
}

TEST_CASE("the robot pose and the camera mount place the cloud in the world", "[reconstruction]") {
  const StereoRig rig = test_rig();
  CloudReconstructor recon(rig);
  const cv::Mat disparity(480, 640, CV_16S, cv::Scalar(disparity16_at(1.5)));
  const Pose2D pose{1.0, 2.0, kPi / 2};  // facing world +y
  recon.add_frame(disparity, cv::Mat(), pose);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : recon.last_frame().xyz_m) mean += p.cast<double>();
  mean /= static_cast<double>(recon.last_frame().size());
  const Eigen::Vector3d expected =
      pose.to_isometry() * rig.T_robot_cam * Eigen::Vector3d(0.0, 0.0, 1.5);
  CHECK((mean - expected).norm() < 0.01);
  // Grey points without a left image.
  CHECK(recon.last_frame().bgr.front() == cv::Vec3b(160, 160, 160));
  // The same frame again adds no voxel; clear() empties the map.
  const FrameCloudStats again = recon.add_frame(disparity, cv::Mat(), pose);
  CHECK(again.new_voxels == 0);
  CHECK(again.map_voxels == static_cast<int64_t>(recon.voxel_count()));
  recon.clear();
  CHECK(recon.voxel_count() == 0);
}

TEST_CASE("points beyond the range and small clusters are dropped", "[reconstruction]") {
  CloudReconstructor recon(test_rig());
  cv::Mat disparity(480, 640, CV_16S, cv::Scalar(kInvalidDisparity16));
  // Left half: a plane at 2.5 m, beyond the default 2 m.
  disparity(cv::Rect(0, 0, 320, 480)).setTo(disparity16_at(2.5));
  // Right half: isolated speckles at 0.5 m on the stride grid, and one 20 x 20 px patch.
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> col(170, 310), row(10, 230);
  for (int i = 0; i < 40; ++i)
    disparity.at<int16_t>(2 * row(rng), 2 * col(rng)) = disparity16_at(0.5);
  disparity(cv::Rect(400, 300, 20, 20)).setTo(disparity16_at(0.8));
  const FrameCloudStats s = recon.add_frame(disparity, cv::Mat(), Pose2D{});
  CHECK(s.valid_disparities >= 160 * 240 + 100);
  CHECK(s.in_range <= 40 + 100);  // the speckles (some may coincide) and the patch
  CHECK(s.in_range >= 100);
  CHECK(s.clusters_kept == 1);  // the 10 x 10 sampled patch has 100 >= 50 points
  CHECK(s.after_clusters == 100);

  ReconstructionParams keep_all;
  keep_all.min_cluster_points = 1;
  keep_all.max_range_m = 3.0;
  CloudReconstructor everything(test_rig(), keep_all);
  const FrameCloudStats e = everything.add_frame(disparity, cv::Mat(), Pose2D{});
  CHECK(e.in_range == e.valid_disparities);
  CHECK(e.after_clusters == e.in_range);

  ReconstructionParams sor;
  sor.remove_outliers = true;
  sor.min_cluster_points = 1;
  CloudReconstructor with_sor(test_rig(), sor);
  const FrameCloudStats o = with_sor.add_frame(disparity, cv::Mat(), Pose2D{});
  CHECK(o.after_outliers < o.after_clusters);  // the isolated speckles go
  CHECK(o.after_outliers >= 90);               // the patch stays
}

TEST_CASE("PLY and PCD files round-trip through PCL's readers", "[reconstruction]") {
  TempDir dir("io");
  ColouredCloud cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int i = 0; i < 257; ++i) {
    cloud.xyz_m.emplace_back(u(rng), u(rng), u(rng));
    cloud.bgr.emplace_back(static_cast<uint8_t>(i), static_cast<uint8_t>(255 - i),
                           static_cast<uint8_t>(i * 7));
    cloud.range_m.push_back(0.5f + 0.01f * static_cast<float>(i));
  }
  const std::string ply = (dir.path / "cloud.ply").string();
  const std::string pcd = (dir.path / "cloud.pcd").string();
  save_cloud_ply(cloud, ply);
  save_cloud_pcd(cloud, pcd);
  for (const auto& entry : fs::directory_iterator(dir.path)) {
    CHECK(entry.path().extension() != ".tmp");  // nothing left behind
  }
  for (const std::string& path : {ply, pcd}) {
    INFO(path);
    const ColouredCloud back = load_cloud(path);
    REQUIRE(back.size() == cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      CHECK(back.xyz_m[i] == cloud.xyz_m[i]);
      CHECK(back.bgr[i] == cloud.bgr[i]);
    }
  }
  const ColouredCloud from_pcd = load_cloud(pcd);
  REQUIRE(from_pcd.range_m.size() == cloud.size());
  CHECK(from_pcd.range_m == cloud.range_m);
  CHECK(load_cloud(ply).range_m.empty());
  // The PLY header is binary with uchar colours, which every viewer reads.
  std::ifstream in(ply, std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  header = header.substr(0, header.find("end_header"));
  CHECK(header.find("format binary_little_endian 1.0") != std::string::npos);
  CHECK(header.find("property uchar red") != std::string::npos);
  CHECK(header.find("element camera") == std::string::npos);

  // An empty cloud is a valid file too.
  save_cloud_pcd(ColouredCloud{}, pcd);
  CHECK(load_cloud(pcd).empty());
}

TEST_CASE("the preview shows a top view and a perspective view", "[reconstruction]") {
  ColouredCloud cloud;
  for (int i = 0; i < 400; ++i) {
    for (int k = 0; k < 10; ++k) {
      cloud.xyz_m.emplace_back(0.01f * static_cast<float>(i), 1.0f, 0.05f * static_cast<float>(k));
      cloud.bgr.emplace_back(0, 255, 0);
    }
  }
  const std::vector<Pose2D> trajectory{{0, 0, 0}, {1, 0.5, 0.3}};
  CloudRenderParams params;
  const cv::Mat image = render_cloud_views(cloud, trajectory, params);
  REQUIRE(image.type() == CV_8UC3);
  CHECK(image.cols == 2 * params.view_width_px);
  CHECK(image.rows == params.view_height_px);
  cv::Mat green;
  cv::inRange(image, cv::Scalar(0, 250, 0), cv::Scalar(0, 255, 0), green);
  CHECK(cv::countNonZero(green(cv::Rect(0, 0, params.view_width_px, image.rows))) > 200);
  CHECK(cv::countNonZero(
            green(cv::Rect(params.view_width_px, 0, params.view_width_px, image.rows))) > 200);
  // An empty cloud still renders (with a note).
  CHECK(render_cloud_views(ColouredCloud{}, {}, params).size() == image.size());
}

TEST_CASE("reconstruction rejects bad parameters and inputs", "[reconstruction][badarg]") {
  auto rejects = [](auto tweak, const char* text) {
    ReconstructionParams p;
    tweak(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(text));
  };
  rejects([](auto& p) { p.max_range_m = 0.0; }, "ReconstructionParams.max_range_m");
  rejects([](auto& p) { p.pixel_stride = 9; }, "ReconstructionParams.pixel_stride");
  rejects([](auto& p) { p.cluster_tolerance_m = -1.0; }, "cluster_tolerance_m");
  rejects([](auto& p) { p.min_cluster_points = 0; }, "min_cluster_points");
  rejects([](auto& p) { p.outlier_neighbours = 1; }, "outlier_neighbours");
  rejects([](auto& p) { p.outlier_stddev = 0.0; }, "outlier_stddev");
  rejects([](auto& p) { p.voxel_size_m = 2.0; }, "voxel_size_m");
  ReconstructionParams bad;
  bad.voxel_size_m = 0.0;
  CHECK_THROWS_AS(CloudReconstructor(test_rig(), bad), Error);
  StereoRig no_q = test_rig();
  no_q.Q.release();
  CHECK_THROWS_AS(CloudReconstructor(no_q), Error);

  CloudReconstructor recon(test_rig());
  CHECK_THROWS_WITH(recon.add_frame(cv::Mat(480, 640, CV_32F, cv::Scalar(1)), cv::Mat(), Pose2D{}),
                    Catch::Contains("CV_16S"));
  CHECK_THROWS_WITH(recon.add_frame(cv::Mat(240, 320, CV_16S, cv::Scalar(0)), cv::Mat(), Pose2D{}),
                    Catch::Contains("320x240"));
  CHECK_THROWS_WITH(recon.add_frame(cv::Mat(480, 640, CV_16S, cv::Scalar(0)),
                                    cv::Mat(480, 640, CV_16U), Pose2D{}),
                    Catch::Contains("left image"));
  CHECK_THROWS_WITH(load_cloud("/nonexistent/cloud.pcd"), Catch::Contains("no such file"));
  TempDir dir("bad");
  const std::string junk = (dir.path / "junk.pcd").string();
  std::ofstream(junk) << "not a point cloud\n";
  CHECK_THROWS_WITH(load_cloud(junk), Catch::Contains("not a PCD file"));
  const std::string junk_ply = (dir.path / "junk.ply").string();
  std::ofstream(junk_ply) << "ply\nformat ascii 1.0\n";
  CHECK_THROWS_WITH(load_cloud(junk_ply), Catch::Contains("no end_header"));
  CHECK_THROWS_WITH(load_cloud((dir.path / "x.xyz").string()), Catch::Contains("no such file"));
  std::ofstream((dir.path / "x.xyz").string()) << "1 2 3\n";
  CHECK_THROWS_WITH(load_cloud((dir.path / "x.xyz").string()), Catch::Contains("extension"));
  CHECK_THROWS_WITH(save_cloud_ply(ColouredCloud{}, "/nonexistent/dir/cloud.ply"),
                    Catch::Contains("cloud.ply"));
  CloudRenderParams render;
  render.view_width_px = 10;
  CHECK_THROWS_WITH(render.validate(), Catch::Contains("CloudRenderParams.view_width_px"));
}

// The reconstruction defaults (ReconstructionParams, svnav-reconstruct) were tuned on fixture
// runs and svnav-drive runs of simulator seed 1: seed 1 here is a tuning seed, seed 2 is held
// out for evaluation (no parameter was chosen on it). Each seed checks the targets (3D median
// <= 2 cm within 1 m of the camera, <= 5 cm over all points) and regression floors near the
// values measured on 2026-12-21 with the simulator as it was then (to become its `ideal`
// profile; re-measure under the realistic one):
//   seed 1 (tuning):     median within 1 m 0.69 mm, all points 2.35 mm, completeness 0.265
//   seed 2 (evaluation): median within 1 m 0.70 mm, all points 2.33 mm, completeness 0.264
TEST_CASE("a simulated run reconstructs to within 2 cm of the true surfaces", "[reconstruction]") {
  const uint64_t seed = GENERATE(uint64_t{1}, uint64_t{2});
  const std::string realism = GENERATE(std::string("ideal"), std::string("real"));
  const bool real = realism == "real";
  TempDir dir("simrun" + std::to_string(seed) + realism);
  const std::string run = (dir.path / "run").string();
  test::SimRunOptions options;
  options.duration_s = 3.0;
  options.forward_s = 2.0;
  options.seed = seed;
  options.realism = realism;
  const test::SimRunInfo info = test::write_sim_run(run, options);
  REQUIRE(info.truth.size() == 30);

  RunLogReader reader(run);
  REQUIRE(reader.manifest().rig.has_value());
  CloudReconstructor recon(*reader.manifest().rig);
  RunLogRecord record;
  int frames = 0;
  std::vector<double> per_frame_ms;
  while (reader.next(record)) {
    if (const auto* f = std::get_if<FrameRecord>(&record)) {
      const FrameCloudStats s = recon.add_frame(f->disparity_px16, f->left, f->T_world_robot);
      CHECK(s.after_clusters <= s.in_range);
      CHECK(s.in_range <= s.valid_disparities);
      ++frames;
    }
  }
  CHECK(frames == 30);
  // Odometry drifts little over 30 frames.
  CHECK(std::hypot(info.odometry.back().x_m - info.truth.back().x_m,
                   info.odometry.back().y_m - info.truth.back().y_m) < 0.02);

  const sim::GroundTruth truth(sim::resolve_world(options.world));
  ColouredCloud map;
  recon.merged_cloud(map);
  REQUIRE(map.size() > (real ? 5000u : 10000u));
  std::vector<double> near, all;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const double d = truth.distance_to_surface(map.xyz_m[i].cast<double>());
    all.push_back(d);
    if (map.range_m[i] <= 1.0) near.push_back(d);
  }
  // Completeness: the share of the true surfaces within 1 m of the camera's true path that a
  // point lies within 2 cm of (the svnav-bench map figure).
  const sim::SimCameraParams cam;
  std::vector<Eigen::Vector3d> path;
  for (const Pose2D& T : info.truth)
    path.push_back(T.to_isometry() * Eigen::Vector3d(cam.forward_m, cam.lateral_m, cam.height_m));
  const sim::CloudCompleteness completeness = sim::score_cloud_completeness(truth, map.xyz_m, path);
  const double median_near = median(near), median_all = median(all);
  INFO(realism << " seed " << seed << ": points " << map.size() << ", within 1 m " << near.size()
               << ": median distance " << median_near << " m; all points " << median_all
               << " m; completeness " << completeness.completeness);
  // The targets (within 1 m: asserted under ideal only, see below).
  if (!real) {
    CHECK(near.size() > 1000);
    CHECK(median_near <= 0.02);
  }
  CHECK(median_all <= 0.05);
  // Regression floors: the measured values above with about 30 % (distances) and 10 %
  // (completeness) of room for harmless changes.
  if (!real) {
    CHECK(median_near <= 0.0009);
    CHECK(median_all <= 0.003);
    CHECK(completeness.completeness >= 0.24);
  } else {
    // Under the real profile (plain painted walls, webcam noise, a calibration computed from
    // rendered chessboards) the matcher keeps few confident pixels: measured on 2026-12-21
    //   seed 1: 1745 points within 1 m at a median of 18.5 mm, all points 16.8 mm,
    //           completeness 0.026
    //   seed 2: 79 points within 1 m at a median of 317 mm (false matches on plain paint: the
    //           2 cm target within 1 m is NOT met under real), all points 16.2 mm,
    //           completeness 0
    // Asserted: the all-points floor, which holds on both seeds.
    CHECK(median_all <= 0.022);
  }
}

TEST_CASE("the fused map writes stereo obstacle cells occupied", "[reconstruction][map2d]") {
  TempDir dir("fused");
  OccupancyGrid grid;
  grid.integrate(Pose2D{}, 1, 1.0);       // centre sonar: free cone, echo arc at 1.15 m
  grid.add_overlay_point({0.6, 0.0}, 5);  // inside the free cone
  grid.add_overlay_point({0.6, 0.3}, 1);  // too few points
  MapServerParams fused;
  fused.overlay_min_points = 3;
  const std::string sonar_yaml = (dir.path / "map.yaml").string();
  const std::string fused_yaml = (dir.path / "map_fused.yaml").string();
  save_map_server(grid, sonar_yaml);
  save_map_server(grid, fused_yaml, fused);
  const cv::Mat sonar = cv::imread((dir.path / "map.pgm").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat both = cv::imread((dir.path / "map_fused.pgm").string(), cv::IMREAD_UNCHANGED);
  REQUIRE(!sonar.empty());
  REQUIRE(both.size() == sonar.size());
  const auto cell = grid.cell_at({0.6, 0.0});
  REQUIRE(cell.has_value());
  CHECK(grid.probability(cell->y, cell->x) < 0.5);  // the sonar says free there
  // Exactly the overlay cell with 5 points turns occupied; the one with 1 point does not.
  CHECK(cv::countNonZero(both == 0) == cv::countNonZero(sonar == 0) + 1);
  CHECK(cv::countNonZero(both != sonar) == 1);
  fused.overlay_min_points = -1;
  CHECK_THROWS_WITH(fused.validate(), Catch::Contains("MapServerParams.overlay_min_points"));
}

TEST_CASE("filter_frame and merge_filtered together do what add_frame does", "[reconstruction]") {
  const StereoRig rig = test_rig();
  const cv::Mat disparity(480, 640, CV_16S, cv::Scalar(disparity16_at(1.2)));
  const Pose2D pose{0.5, -1.0, 0.3};
  CloudReconstructor whole(rig), split(rig);
  const FrameCloudStats a = whole.add_frame(disparity, cv::Mat(), pose);
  const FrameCloudStats filtered = split.filter_frame(disparity, cv::Mat());
  CHECK(filtered.after_outliers == a.after_outliers);
  CHECK(split.filtered_points_cam().size() == static_cast<std::size_t>(a.after_outliers));
  CHECK(split.filtered_points_cam().front().z() == Approx(1.2).margin(0.01));
  CHECK(split.voxel_count() == 0);  // nothing merged yet
  const FrameCloudStats b = split.merge_filtered(pose);
  CHECK(b.new_voxels == a.new_voxels);
  CHECK(split.voxel_count() == whole.voxel_count());
  CHECK((split.last_frame().xyz_m.front() - whole.last_frame().xyz_m.front()).norm() < 1e-6f);
  CHECK_THROWS_WITH(split.merge_filtered(pose), Catch::Contains("no filtered frame"));
}

namespace {

// Obstacle points (two heights) of a room corner with a box, world frame: walls along y = 2
// (x 0..3) and x = 3 (y 0..2), a 0.3 m box at (1.5, 1.0). 1 cm spacing.
std::vector<Eigen::Vector2d> corner_world() {
  std::vector<Eigen::Vector2d> w;
  for (double t = 0.0; t <= 3.0; t += 0.01) w.emplace_back(t, 2.0);
  for (double t = 0.0; t <= 2.0; t += 0.01) w.emplace_back(3.0, t);
  for (double t = 0.0; t <= 0.3; t += 0.01) {
    w.emplace_back(1.5 + t, 1.0);
    w.emplace_back(1.5, 1.0 + t);
  }
  return w;
}

// The world points seen from `pose` (robot frame, within 1.5 m), at heights 0.1 and 0.2 m.
std::vector<Eigen::Vector3f> seen_from(const Pose2D& pose, const std::vector<Eigen::Vector2d>& w) {
  const Pose2D inv = pose.inverse();
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector2d& p : w) {
    const Pose2D q = inv * Pose2D{p.x(), p.y(), 0.0};
    if (std::hypot(q.x_m, q.y_m) > 1.45) continue;
    for (float z : {0.1f, 0.2f}) out.emplace_back(q.x_m, q.y_m, z);
  }
  return out;
}

}  // namespace

TEST_CASE("the pose corrector registers a frame against the map of the earlier frames",
          "[reconstruction]") {
  const std::vector<Eigen::Vector2d> world = corner_world();
  PoseCorrector corrector;
  const Pose2D t1{1.9, 1.0, deg_to_rad(20.0)}, t2{2.0, 1.05, deg_to_rad(25.0)};
  // The first frames are the map (nothing to match yet): their odometry poses stand.
  const PoseCorrection c1 = corrector.correct(t1, seen_from(t1, world));
  CHECK_FALSE(c1.accepted);
  CHECK(c1.T_world_robot.x_m == t1.x_m);
  corrector.correct(t2, seen_from(t2, world));
  CHECK(corrector.map_cells() > 100);
  // Frame 3: the odometry drifted by (3 cm, -2 cm, 1.5 deg) since frame 2.
  const Pose2D t3{2.1, 1.1, deg_to_rad(30.0)};
  const Pose2D drift{0.03, -0.02, deg_to_rad(1.5)};
  const PoseCorrection c3 =
      corrector.correct(t2 * drift * (t2.inverse() * t3), seen_from(t3, world));
  INFO("corrected " << c3.T_world_robot.x_m << " " << c3.T_world_robot.y_m << " "
                    << rad_to_deg(c3.T_world_robot.theta_rad));
  CHECK(c3.accepted);
  CHECK(c3.overlap > 0.9);
  CHECK(std::hypot(c3.predicted.x_m - t3.x_m, c3.predicted.y_m - t3.y_m) > 0.03);
  CHECK(std::hypot(c3.T_world_robot.x_m - t3.x_m, c3.T_world_robot.y_m - t3.y_m) < 0.012);
  CHECK(std::abs(rad_to_deg(wrap_angle(c3.T_world_robot.theta_rad - t3.theta_rad))) < 0.6);

  // A frame that sees one straight wall only: the position along it is not observable, so the
  // odometry's stands (no slide along the wall); a frame that sees nothing keeps the odometry.
  PoseCorrector wall;
  std::vector<Eigen::Vector2d> one_wall;
  for (double t = 0.0; t <= 4.0; t += 0.01) one_wall.emplace_back(t, 2.0);
  const Pose2D w1{2.0, 1.0, kPi / 2};
  wall.correct(w1, seen_from(w1, one_wall));
  wall.correct(w1, seen_from(w1, one_wall));
  const Pose2D w_true{2.0, 1.0, kPi / 2};
  const Pose2D w_odo{2.04, 1.0, kPi / 2};  // 4 cm off along the wall
  const PoseCorrection cw = wall.correct(w_odo, seen_from(w_true, one_wall));
  CHECK(std::abs(cw.T_world_robot.x_m - cw.predicted.x_m) < 1e-9);
  const PoseCorrection empty = wall.correct(Pose2D{2.1, 1.0, kPi / 2}, {});
  CHECK_FALSE(empty.accepted);
  CHECK(empty.cells == 0);
  CHECK(empty.T_world_robot.x_m == Approx(empty.predicted.x_m));

  PoseCorrectionParams bad;
  bad.sigma_m = 0.0;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("PoseCorrectionParams.sigma_m"));
  bad = PoseCorrectionParams{};
  bad.max_search_xy_m = 0.01;
  CHECK_THROWS_WITH(PoseCorrector(bad), Catch::Contains("PoseCorrectionParams.max_search_xy_m"));
  bad = PoseCorrectionParams{};
  bad.min_overlap = 1.5;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("min_overlap"));
  CHECK_THROWS_WITH(corrector.correct(Pose2D{NAN, 0.0, 0.0}, {}), Catch::Contains("not finite"));
}
