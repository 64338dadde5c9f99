#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "svnav/camera.hpp"
#include "svnav/error.hpp"

namespace fs = std::filesystem;
using namespace svnav;

namespace {

const std::string kData = SVNAV_OPENCV_DATA_DIR;

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::path(SVNAV_BINARY_DIR) / "tests" / "tmp" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string file_name(const std::string& path) {
  return fs::path(path).filename().string();
}

void touch(const std::string& path) {
  std::ofstream(path) << "x";
}

}  // namespace

TEST_CASE("image paths: printf patterns, globs, directories, list files and their errors",
          "[camera][badarg]") {
  SECTION("printf patterns list every existing index in numeric order, gaps allowed") {
    const auto left = expand_image_paths(kData + "/left%02d.jpg");
    REQUIRE(left.size() == 13);  // left01..left14 without left10
    CHECK(file_name(left.front()) == "left01.jpg");
    CHECK(file_name(left[8]) == "left09.jpg");
    CHECK(file_name(left[9]) == "left11.jpg");
    CHECK(file_name(left.back()) == "left14.jpg");
    // "%d" does not match zero-padded names: only left11..left14 print that way.
    const auto unpadded = expand_image_paths(kData + "/left%d.jpg");
    REQUIRE(unpadded.size() == 4);
    CHECK(file_name(unpadded.front()) == "left11.jpg");
  }
  SECTION("globs, directories and list files") {
    const std::string dir = fresh_dir("camera_paths");
    for (const char* n : {"img10.png", "img2.png", "img1.png", "notes.txt"}) touch(dir + "/" + n);
    fs::create_directories(dir + "/sub");
    touch(dir + "/sub/a.jpg");

    // Directory: image files only, natural order.
    auto d = expand_image_paths(dir);
    REQUIRE(d.size() == 3);
    CHECK(file_name(d[0]) == "img1.png");
    CHECK(file_name(d[1]) == "img2.png");
    CHECK(file_name(d[2]) == "img10.png");

    auto g = expand_image_paths(dir + "/img*.png");
    REQUIRE(g.size() == 3);
    CHECK(file_name(g[2]) == "img10.png");
    CHECK(expand_image_paths(dir + "/*/a.jpg").size() == 1);
    CHECK(expand_image_paths(kData + "/right0?.jpg").size() == 9);

    // List file: comments, blank lines, relative paths from the list's folder, absolute paths.
    std::ofstream(dir + "/list.txt") << "# pairs\n\nimg2.png\n  sub/a.jpg  \n"
                                     << kData << "/left01.jpg\n";
    auto l = expand_image_paths(dir + "/list.txt");
    REQUIRE(l.size() == 3);
    CHECK(l[0] == (fs::path(dir) / "img2.png").string());
    CHECK(l[1] == (fs::path(dir) / "sub/a.jpg").string());
    CHECK(file_name(l[2]) == "left01.jpg");

    CHECK(expand_image_paths(dir + "/img1.png") == std::vector<std::string>{dir + "/img1.png"});
  }
  SECTION("image set errors name the specification") {
    const std::string dir = fresh_dir("camera_paths_bad");
    CHECK_THROWS_WITH(expand_image_paths(dir + "/nothing*.png"),
                      "'" + dir + "/nothing*.png': no image files match");
    CHECK_THROWS_WITH(expand_image_paths(dir + "/missing.png"),
                      Catch::Contains("no such file or directory"));
    CHECK_THROWS_WITH(expand_image_paths(""), Catch::Contains("empty"));
    CHECK_THROWS_WITH(expand_image_paths(dir), Catch::Contains("no image files match"));
    std::ofstream(dir + "/list.txt") << "a.png\n";
    CHECK_THROWS_WITH(
        expand_image_paths(dir + "/list.txt"),
        Catch::Contains("list.txt' line 1: no such file") && Catch::Contains("a.png"));
    std::ofstream(dir + "/empty.txt") << "# nothing\n";
    CHECK_THROWS_WITH(expand_image_paths(dir + "/empty.txt"), Catch::Contains("no image files"));
  }
}

TEST_CASE("image sequence pair", "[camera][badarg]") {
  SECTION("image sequence pair reads every pair with frame-rate stamps") {
    auto src = open_image_sequence_pair(kData + "/left%02d.jpg", kData + "/right??.jpg", 10.0);
    CHECK(src->image_size() == cv::Size(640, 480));
    CHECK_THAT(src->description(), Catch::Contains("13 pairs"));
    StereoFrame f;
    int n = 0;
    while (src->read(f)) {
      CHECK(f.sequence == n);
      CHECK(f.stamp_ns == n * 100'000'000LL);
      CHECK(f.left.size() == cv::Size(640, 480));
      CHECK(f.left.type() == CV_8UC1);  // the OpenCV chessboards are grey JPEGs
      CHECK(f.right.type() == f.left.type());
      ++n;
    }
    CHECK(n == 13);
    CHECK_FALSE(src->read(f));
    // The first pair is the first file of each sequence.
    auto again = open_image_sequence_pair(kData + "/left%02d.jpg", kData + "/right%02d.jpg");
    REQUIRE(again->read(f));
    const cv::Mat l01 = cv::imread(kData + "/left01.jpg", cv::IMREAD_GRAYSCALE);
    CHECK(cv::norm(f.left, l01, cv::NORM_INF) == 0.0);
  }
  SECTION("image sequence pair: grey and colour mix, and its errors") {
    const std::string dir = fresh_dir("camera_sequence");
    const cv::Mat grey = cv::imread(kData + "/left01.jpg", cv::IMREAD_GRAYSCALE);
    cv::Mat colour;
    cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
    cv::imwrite(dir + "/l0.png", grey);
    cv::imwrite(dir + "/r0.png", colour);
    cv::Mat small;
    cv::resize(grey, small, {320, 240});
    cv::imwrite(dir + "/l1.png", grey);
    cv::imwrite(dir + "/r1.png", small);
    std::ofstream(dir + "/l2.png") << "broken";
    cv::imwrite(dir + "/r2.png", grey);

    auto src = open_image_sequence_pair(dir + "/l*.png", dir + "/r*.png");
    StereoFrame f;
    REQUIRE(src->read(f));
    CHECK(f.left.type() == CV_8UC3);  // converted to match the colour right image
    CHECK(f.right.type() == CV_8UC3);
    CHECK_THROWS_WITH(src->read(f), Catch::Contains("r1.png' is 320x240"));
    // A failed pair is skipped: the caller may go on reading.
    CHECK_THROWS_WITH(src->read(f), Catch::Contains("l2.png': cannot read it"));
    CHECK_FALSE(src->read(f));

    CHECK_THROWS_WITH(open_image_sequence_pair(kData + "/left%02d.jpg", kData + "/right0*.jpg"),
                      Catch::Contains("13 left images") && Catch::Contains("9 right images"));
    CHECK_THROWS_WITH(
        open_image_sequence_pair(kData + "/left%02d.jpg", kData + "/right%02d.jpg", 0),
        Catch::Contains("fps must be > 0"));
    CHECK_THROWS_WITH(open_image_sequence_pair(dir + "/none*.png", kData + "/right%02d.jpg"),
                      Catch::Contains("no image files match"));
  }
}

TEST_CASE("video pair", "[camera][badarg]") {
  SECTION("video pair reads both files frame by frame") {
    const std::string dir = fresh_dir("camera_video");
    const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    cv::VideoWriter wl(dir + "/l.avi", fourcc, 25.0, {640, 480});
    cv::VideoWriter wr(dir + "/r.avi", fourcc, 25.0, {640, 480});
    REQUIRE(wl.isOpened());
    REQUIRE(wr.isOpened());
    for (int id : {1, 2, 3, 4, 5}) {
      char name[32];
      std::snprintf(name, sizeof name, "/left%02d.jpg", id);
      wl.write(cv::imread(kData + name));
      std::snprintf(name, sizeof name, "/right%02d.jpg", id);
      wr.write(cv::imread(kData + name));
    }
    wr.write(cv::imread(kData + "/right06.jpg"));  // one frame longer: the pair ends at 5
    wl.release();
    wr.release();

    auto src = open_video_pair(dir + "/l.avi", dir + "/r.avi");
    CHECK(src->image_size() == cv::Size(640, 480));
    CHECK_THAT(src->description(), Catch::Contains("l.avi"));
    StereoFrame f;
    int n = 0;
    const uchar* buffer = nullptr;
    while (src->read(f)) {
      CHECK(f.sequence == n);
      CHECK(f.stamp_ns == n * 40'000'000LL);
      CHECK(f.left.type() == CV_8UC3);
      if (n == 1) buffer = f.left.data;
      if (n > 1) CHECK(f.left.data == buffer);  // decoded into the same buffer
      ++n;
    }
    CHECK(n == 5);
    // Decoded frames are close to the images (MJPG is lossy).
    auto first = open_video_pair(dir + "/l.avi", dir + "/r.avi");
    REQUIRE(first->read(f));
    cv::Mat grey, diff;
    cv::cvtColor(f.left, grey, cv::COLOR_BGR2GRAY);
    cv::absdiff(grey, cv::imread(kData + "/left01.jpg", cv::IMREAD_GRAYSCALE), diff);
    CHECK(cv::mean(diff)[0] < 3.0);
  }
  SECTION("video pair errors: missing files and different sizes") {
    const std::string dir = fresh_dir("camera_video_bad");
    cv::VideoWriter small(dir + "/small.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                          {320, 240});
    cv::VideoWriter big(dir + "/big.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                        {640, 480});
    small.write(cv::Mat(240, 320, CV_8UC3, cv::Scalar(10, 20, 30)));
    big.write(cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30)));
    small.release();
    big.release();
    CHECK_THROWS_WITH(open_video_pair(dir + "/small.avi", dir + "/big.avi"),
                      Catch::Contains("is 320x240") && Catch::Contains("is 640x480"));
    CHECK_THROWS_WITH(open_video_pair(dir + "/missing.avi", dir + "/big.avi"),
                      Catch::Contains("missing.avi': no such file"));
  }
}

TEST_CASE("webcam pair: parameter checks and devices that do not exist", "[camera][badarg]") {
  WebcamParams p;
  CHECK_NOTHROW(p.validate());
  p.size = {8, 8};
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("WebcamParams.size"));
  p = {};
  p.fps = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("WebcamParams.fps"));
  p = {};
  p.buffer_frames = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("WebcamParams.buffer_frames"));
  CHECK_THROWS_WITH(open_webcam_pair("/dev/video98", "/dev/video99"),
                    "camera '/dev/video98': no such device");
  CHECK_THROWS_WITH(open_webcam_pair("3", "3"), Catch::Contains("same device"));
  CHECK_THROWS_WITH(open_webcam_pair("97", "/dev/video97"), Catch::Contains("same device"));
  CHECK_THROWS_WITH(open_webcam_pair("97", "98"),
                    Catch::Contains("camera '97'") && Catch::Contains("/dev/video97"));
  // A file that is not a video device fails to open through V4L2.
  CHECK_THROWS_WITH(open_webcam_pair(kData + "/left01.jpg", kData + "/right01.jpg"),
                    Catch::Contains("cannot open it with V4L2"));
}
