#include "svnav/stereo_rig.hpp"

#include "svnav/error.hpp"

namespace svnav {

StereoRig StereoRig::ideal(cv::Size image_size, double focal_px, double baseline_m,
                           cv::Point2d c_px) {
  require(image_size.width > 0 && image_size.height > 0,
          "StereoRig::ideal: image size must be positive");
  require(focal_px > 0.0, "StereoRig::ideal: focal_px must be > 0");
  require(baseline_m > 0.0, "StereoRig::ideal: baseline_m must be > 0");
  if (c_px.x < 0.0 || c_px.y < 0.0) {
    c_px = {(image_size.width - 1) * 0.5, (image_size.height - 1) * 0.5};
  }
  StereoRig rig;
  rig.image_size = image_size;
  rig.K1 = (cv::Mat_<double>(3, 3) << focal_px, 0, c_px.x, 0, focal_px, c_px.y, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = cv::Mat::zeros(1, 5, CV_64F);
  rig.D2 = cv::Mat::zeros(1, 5, CV_64F);
  rig.R = cv::Mat::eye(3, 3, CV_64F);
  rig.T = (cv::Mat_<double>(3, 1) << -baseline_m, 0, 0);
  // E = [T]x R, F = K2^-T E K1^-1.
  const cv::Mat Tx = (cv::Mat_<double>(3, 3) << 0, 0, 0, 0, 0, baseline_m, 0, -baseline_m, 0);
  rig.E = Tx * rig.R;
  rig.F = rig.K2.inv().t() * rig.E * rig.K1.inv();
  rig.R1 = cv::Mat::eye(3, 3, CV_64F);
  rig.R2 = cv::Mat::eye(3, 3, CV_64F);
  rig.P1 = (cv::Mat_<double>(3, 4) << focal_px, 0, c_px.x, 0, 0, focal_px, c_px.y, 0, 0, 0, 1, 0);
  rig.P2 = rig.P1.clone();
  rig.P2.at<double>(0, 3) = -focal_px * baseline_m;
  // Q as cv::stereoRectify builds it, with Tx = -baseline and equal principal points.
  rig.Q = (cv::Mat_<double>(4, 4) << 1, 0, 0, -c_px.x, 0, 1, 0, -c_px.y, 0, 0, 0, focal_px, 0, 0,
           1.0 / baseline_m, 0);
  rig.baseline_m = baseline_m;
  rig.rectify = false;
  return rig;
}

}  // namespace svnav

namespace svnav {
namespace {

struct MatShape {
  const char* name;
  int rows;
  int cols;  // 0: any number of columns >= 4 (distortion vectors)
};

constexpr MatShape kMatShapes[] = {
    {"K1", 3, 3}, {"D1", 1, 0}, {"K2", 3, 3}, {"D2", 1, 0}, {"R", 3, 3},  {"T", 3, 1}, {"E", 3, 3},
    {"F", 3, 3},  {"R1", 3, 3}, {"R2", 3, 3}, {"P1", 3, 4}, {"P2", 3, 4}, {"Q", 4, 4}};

const cv::Mat& field(const StereoRig& rig, const std::string& name) {
  if (name == "K1") return rig.K1;
  if (name == "D1") return rig.D1;
  if (name == "K2") return rig.K2;
  if (name == "D2") return rig.D2;
  if (name == "R") return rig.R;
  if (name == "T") return rig.T;
  if (name == "E") return rig.E;
  if (name == "F") return rig.F;
  if (name == "R1") return rig.R1;
  if (name == "R2") return rig.R2;
  if (name == "P1") return rig.P1;
  if (name == "P2") return rig.P2;
  return rig.Q;
}

cv::Mat& field(StereoRig& rig, const std::string& name) {
  return const_cast<cv::Mat&>(field(static_cast<const StereoRig&>(rig), name));
}

std::string shape_rule(const MatShape& s) {
  if (s.cols == 0) return "a 1xN matrix with N >= 4";
  return "a " + std::to_string(s.rows) + "x" + std::to_string(s.cols) + " matrix";
}

bool has_shape(const cv::Mat& m, const MatShape& s) {
  if (m.empty() || m.channels() != 1) return false;
  if (s.cols == 0) return m.rows == 1 && m.cols >= 4;
  return m.rows == s.rows && m.cols == s.cols;
}

void write_rig(cv::FileStorage& fs, const StereoRig& rig) {
  fs << "format_version" << kStereoRigFormatVersion;
  fs << "image_width" << rig.image_size.width;
  fs << "image_height" << rig.image_size.height;
  for (const MatShape& s : kMatShapes) fs << s.name << field(rig, s.name);
  fs << "baseline_m" << rig.baseline_m;
  fs << "rectify" << static_cast<int>(rig.rectify);
  cv::Mat T(4, 4, CV_64F);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T.at<double>(r, c) = rig.T_robot_cam.matrix()(r, c);
  fs << "T_robot_cam" << T;
}

StereoRig read_rig(const cv::FileStorage& fs, const std::string& origin) {
  auto fail = [&](const std::string& name, const std::string& rule) -> Error {
    return Error(origin + ": field '" + name + "' " + rule);
  };
  auto node = [&](const std::string& name) {
    cv::FileNode n = fs[name];
    if (n.empty()) throw fail(name, "is missing");
    return n;
  };
  auto number = [&](const std::string& name) {
    cv::FileNode n = node(name);
    if (!n.isInt() && !n.isReal()) throw fail(name, "must be a number");
    return static_cast<double>(n);
  };

  const double version = number("format_version");
  if (version != static_cast<int>(version) || version < 1)
    throw fail("format_version", "must be a positive integer");
  if (version > kStereoRigFormatVersion)
    throw fail("format_version", "is " + std::to_string(static_cast<int>(version)) +
                                     ", newer than this library's " +
                                     std::to_string(kStereoRigFormatVersion));

  StereoRig rig;
  const double w = number("image_width"), h = number("image_height");
  if (w < 1 || h < 1 || w != static_cast<int>(w) || h != static_cast<int>(h))
    throw fail("image_width/image_height", "must be positive integers");
  rig.image_size = {static_cast<int>(w), static_cast<int>(h)};
  for (const MatShape& s : kMatShapes) {
    cv::Mat m;
    try {
      node(s.name) >> m;
    } catch (const cv::Exception&) {
      throw fail(s.name, "must be " + shape_rule(s));
    }
    if (!has_shape(m, s)) throw fail(s.name, "must be " + shape_rule(s));
    m.convertTo(field(rig, s.name), CV_64F);
  }
  rig.baseline_m = number("baseline_m");
  if (!(rig.baseline_m > 0.0)) throw fail("baseline_m", "must be > 0");
  const double rectify = number("rectify");
  if (rectify != 0 && rectify != 1) throw fail("rectify", "must be 0 or 1");
  rig.rectify = rectify != 0;
  cv::Mat T;
  try {
    node("T_robot_cam") >> T;
  } catch (const cv::Exception&) {
    throw fail("T_robot_cam", "must be a 4x4 matrix");
  }
  if (T.rows != 4 || T.cols != 4 || T.channels() != 1)
    throw fail("T_robot_cam", "must be a 4x4 matrix");
  T.convertTo(T, CV_64F);
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = T.at<double>(r, c);
  rig.T_robot_cam.matrix() = M;
  return rig;
}

}  // namespace

void StereoRig::validate() const {
  require(image_size.width > 0 && image_size.height > 0, "StereoRig.image_size must be positive");
  for (const MatShape& s : kMatShapes) {
    require(has_shape(field(*this, s.name), s),
            std::string("StereoRig.") + s.name + " must be " + shape_rule(s));
  }
  require(baseline_m > 0.0, "StereoRig.baseline_m must be > 0");
}

std::string stereo_rig_to_yaml(const StereoRig& rig) {
  rig.validate();
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  write_rig(fs, rig);
  return fs.releaseAndGetString();
}

StereoRig stereo_rig_from_yaml(const std::string& yaml, const std::string& origin) {
  cv::FileStorage fs;
  try {
    fs.open(yaml, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw Error(origin + ": not a valid YAML rig file (" + e.err + ")");
  }
  if (!fs.isOpened()) throw Error(origin + ": not a valid YAML rig file");
  return read_rig(fs, origin);
}

void save_stereo_rig(const StereoRig& rig, const std::string& path) {
  rig.validate();
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot write rig file (" + e.err + ")");
  }
  if (!fs.isOpened()) throw Error(path + ": cannot write rig file");
  write_rig(fs, rig);
  fs.release();
}

StereoRig load_stereo_rig(const std::string& path) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a readable YAML rig file (" + e.err + ")");
  }
  if (!fs.isOpened()) throw Error(path + ": cannot open rig file");
  return read_rig(fs, path);
}

}  // namespace svnav
