#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>

#include "svnav/calibration.hpp"
#include "svnav/camera.hpp"
#include "svnav/error.hpp"
#include "synthetic_board.hpp"
#include "test_util.hpp"

using namespace svnav;

namespace {

// Writes the OpenCV pairs as two MJPG videos, each image held for `repeat` frames (a board
// that is moved, then held still).
void write_videos(const std::string& left, const std::string& right, int repeat) {
  cv::VideoWriter wl(left, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, {640, 480});
  cv::VideoWriter wr(right, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, {640, 480});
  REQUIRE(wl.isOpened());
  REQUIRE(wr.isOpened());
  for (int id : test::opencv_pair_ids()) {
    const cv::Mat l = cv::imread(test::opencv_image("left", id));
    const cv::Mat r = cv::imread(test::opencv_image("right", id));
    for (int k = 0; k < repeat; ++k) {
      wl.write(l);
      wr.write(r);
    }
  }
}

CaptureParams no_motion_check() {
  CaptureParams p;
  p.max_board_motion_px = 0.0;
  return p;
}

}  // namespace

TEST_CASE("capture from an image sequence keeps pairs that add coverage and saves them",
          "[capture]") {
  const std::string dir = test::fresh_dir("capture_sequence");
  const std::string data = SVNAV_OPENCV_DATA_DIR;
  auto source = open_image_sequence_pair(data + "/left%02d.jpg", data + "/right%02d.jpg");
  CalibrationCapture capture(no_motion_check(), dir + "/pairs");
  std::vector<CaptureEvent> events;
  std::atomic<bool> stop{false};
  const CaptureEnd end =
      run_capture(*source, capture, stop,
                  [&](const StereoFrame&, const CaptureEvent& e) { events.push_back(e); });
  CHECK(end == CaptureEnd::kSourceEnded);  // 13 pairs cannot reach min_pairs = 15
  REQUIRE(events.size() == 13);
  const auto& views = capture.views();
  REQUIRE(views.size() >= 5);
  int accepted = 0;
  for (const CaptureEvent& e : events) {
    INFO("frame " << e.sequence << ": " << to_string(e.verdict));
    CHECK((e.verdict == CaptureVerdict::kAccepted || e.verdict == CaptureVerdict::kNoNewCoverage));
    if (e.verdict != CaptureVerdict::kAccepted) {
      CHECK(e.saved_left.empty());
      continue;
    }
    ++accepted;
    CHECK(e.accepted == accepted);
    REQUIRE(std::filesystem::exists(e.saved_left));
    REQUIRE(std::filesystem::exists(e.saved_right));
  }
  CHECK(static_cast<size_t>(accepted) == views.size());
  CHECK(views[0].name == "left_000.png / right_000.png");
  // Every accepted view is farther than 0.2 from the others (in ROS's parameters).
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t j = i + 1; j < views.size(); ++j)
      CHECK(view_distance(view_params(views[i].left_px, {9, 6}, {640, 480}),
                          view_params(views[j].left_px, {9, 6}, {640, 480})) > 0.2);
  CHECK(events.back().coverage.x == Approx(capture.coverage().x));

  // The same first pair again adds nothing.
  StereoFrame first{cv::imread(test::opencv_image("left", 1)),
                    cv::imread(test::opencv_image("right", 1)), 0, 99};
  CHECK(capture.offer(first).verdict == CaptureVerdict::kNoNewCoverage);

  // The saved pairs (lossless PNG) rerun to the same corners and calibration.
  const DetectedViews saved =
      detect_stereo_views(expand_image_paths(dir + "/pairs/left_*.png"),
                          expand_image_paths(dir + "/pairs/right_*.png"), ChessboardParams{});
  REQUIRE(saved.views.size() == views.size());
  for (size_t i = 0; i < views.size(); ++i)
    CHECK(test::mean_error_px(saved.views[i].left_px, views[i].left_px) < 1e-3);
  const StereoCalibration live = capture.calibrate();
  const StereoCalibration files =
      calibrate_stereo(saved.views, saved.image_size, ChessboardParams{});
  CHECK(live.report.pairs_used == static_cast<int>(views.size()));
  CHECK(live.report.rms_px == Approx(files.report.rms_px).epsilon(1e-3));
  CHECK(live.report.rms_px <= 0.45);
}

TEST_CASE("capture from video files waits until the board is held still", "[capture]") {
  const std::string dir = test::fresh_dir("capture_video");
  write_videos(dir + "/left.avi", dir + "/right.avi", 2);
  auto source = open_video_pair(dir + "/left.avi", dir + "/right.avi");
  CalibrationCapture capture(CaptureParams{});  // motion check on, nothing saved
  std::atomic<bool> stop{false};
  int moving = 0;
  std::vector<int64_t> accepted_frames;
  const CaptureEnd end =
      run_capture(*source, capture, stop, [&](const StereoFrame& f, const CaptureEvent& e) {
        CHECK(f.sequence == e.sequence);
        if (e.verdict == CaptureVerdict::kBoardMoving) ++moving;
        if (e.verdict == CaptureVerdict::kAccepted) {
          accepted_frames.push_back(e.sequence);
          CHECK(e.saved_left.empty());
        }
      });
  CHECK(end == CaptureEnd::kSourceEnded);
  REQUIRE(accepted_frames.size() >= 5);
  // A new board position is never accepted on its first frame: the board just moved there.
  for (int64_t s : accepted_frames) CHECK(s % 2 == 1);
  CHECK(moving >= static_cast<int>(accepted_frames.size()));
  CHECK(capture.views().front().name == "frame " + std::to_string(accepted_frames.front()));
}

TEST_CASE("run_capture endings, capture verdicts and bad parameters", "[capture][badarg]") {
  SECTION("run_capture stops on request and when coverage is enough") {
    const std::string data = SVNAV_OPENCV_DATA_DIR;
    {
      auto source = open_image_sequence_pair(data + "/left%02d.jpg", data + "/right%02d.jpg");
      CalibrationCapture capture(no_motion_check());
      std::atomic<bool> stop{false};
      const CaptureEnd end =
          run_capture(*source, capture, stop, [&](const StereoFrame&, const CaptureEvent& e) {
            if (e.accepted == 2) stop = true;
          });
      CHECK(end == CaptureEnd::kStopRequested);
      CHECK(capture.views().size() == 2);
      CHECK_THROWS_WITH(capture.calibrate(), Catch::Contains("only 2 pair(s)"));
    }
    {
      auto source = open_image_sequence_pair(data + "/left%02d.jpg", data + "/right%02d.jpg");
      CaptureParams p = no_motion_check();
      p.min_pairs = 3;
      p.max_pairs = 4;
      CalibrationCapture capture(p);
      std::atomic<bool> stop{false};
      CHECK(run_capture(*source, capture, stop) == CaptureEnd::kDone);
      CHECK(capture.views().size() == 4);
      CHECK(capture.done());
      CHECK(capture.calibrate().report.pairs_used == 4);
    }
  }
  SECTION("capture verdicts for frames without a usable board") {
    CalibrationCapture capture(no_motion_check());
    const cv::Mat board = cv::imread(test::opencv_image("left", 1));
    const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
    CHECK(capture.offer({blank, blank, 0, 0}).verdict == CaptureVerdict::kNoBoard);
    CHECK(capture.offer({blank, board, 0, 1}).verdict == CaptureVerdict::kNoBoardLeft);
    CHECK(capture.offer({board, blank, 0, 2}).verdict == CaptureVerdict::kNoBoardRight);
    const cv::Mat small(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
    CHECK(capture.offer({small, small, 0, 3}).verdict == CaptureVerdict::kWrongSize);
    CHECK(capture.offer({board, small, 0, 4}).verdict == CaptureVerdict::kWrongSize);
    CHECK(capture.image_size() == cv::Size(640, 480));
    CHECK(capture.views().empty());
    CHECK_FALSE(capture.done());
    CHECK(std::string(to_string(CaptureVerdict::kBoardMoving)) == "board moving");
  }
  SECTION("CaptureParams.validate and bad save folders") {
    CaptureParams p;
    CHECK_NOTHROW(p.validate());
    p.min_view_distance = 0.0;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CaptureParams.min_view_distance"));
    p = {};
    p.min_pairs = 2;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CaptureParams.min_pairs"));
    p = {};
    p.max_pairs = 10;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("CaptureParams.max_pairs"));
    p = {};
    p.board.square_m = -1.0;
    CHECK_THROWS_WITH(CalibrationCapture(p), Catch::Contains("ChessboardParams.square_m"));
    const std::string file = test::fresh_dir("capture_badarg") + "/a_file";
    std::ofstream(file) << "x";
    CHECK_THROWS_WITH(CalibrationCapture(CaptureParams{}, file),
                      Catch::Contains("cannot create the folder"));
  }
}
