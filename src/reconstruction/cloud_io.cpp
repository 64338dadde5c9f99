// PLY/PCD writing and reading with PCL's io module; every file goes through a temporary name.
#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "publish_file.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace svnav {
namespace {

pcl::PointCloud<pcl::PointXYZRGB> to_pcl(const ColouredCloud& cloud) {
  require(cloud.bgr.size() == cloud.xyz_m.size(),
          "ColouredCloud: bgr must have one entry per point");
  pcl::PointCloud<pcl::PointXYZRGB> out;
  out.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    pcl::PointXYZRGB& p = out[i];
    p.x = cloud.xyz_m[i].x();
    p.y = cloud.xyz_m[i].y();
    p.z = cloud.xyz_m[i].z();
    p.b = cloud.bgr[i][0];
    p.g = cloud.bgr[i][1];
    p.r = cloud.bgr[i][2];
    p.a = 255;
  }
  out.width = static_cast<uint32_t>(cloud.size());
  out.height = 1;
  out.is_dense = true;
  return out;
}

// PCL's readers crash or print on some malformed files (a text file with no header makes
// PCDReader::read dereference garbage), so the header is checked here first. Returns the number
// of points the header announces.
int64_t checked_header_points(const std::string& path, bool pcd) {
  std::ifstream in(path, std::ios::binary);
  require(static_cast<bool>(in), path + ": cannot open");
  std::string line;
  std::map<std::string, std::string> keys;
  int64_t points = -1;
  if (pcd) {
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream words(line);
      std::string key, rest;
      words >> key;
      std::getline(words, rest);
      keys[key] = rest;
      if (key == "DATA") break;
    }
    for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"}) {
      require(keys.count(k) > 0,
              path + ": not a PCD file (header line " + std::string(k) + " missing)");
    }
    std::istringstream(keys["POINTS"]) >> points;
  } else {
    require(std::getline(in, line) && (line == "ply" || line == "ply\r"),
            path + ": not a PLY file (no 'ply' magic)");
    while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
      std::istringstream words(line);
      std::string element, name;
      words >> element >> name;
      if (element == "element" && name == "vertex") words >> points;
    }
    require(static_cast<bool>(in), path + ": not a PLY file (no end_header)");
  }
  require(points >= 0, path + ": the header gives no point count");
  return points;
}

}  // namespace

void save_cloud_ply(const ColouredCloud& cloud, const std::string& path) {
  const pcl::PointCloud<pcl::PointXYZRGB> pc = to_pcl(cloud);
  publish_file(path, [&](const std::string& tmp) {
    if (pc.empty()) {
      // PLYWriter refuses (and prints about) an empty cloud; an empty PLY is still valid.
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
             "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
             "property uchar blue\nend_header\n";
      return static_cast<bool>(out.flush());
    }
    pcl::PLYWriter writer;
    // use_camera = false: no extra "camera" element, only the vertices.
    return writer.write(tmp, pc, /*binary=*/true, /*use_camera=*/false) == 0;
  });
}

void save_cloud_pcd(const ColouredCloud& cloud, const std::string& path) {
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(to_pcl(cloud), blob);
  if (!cloud.range_m.empty()) {
    require(cloud.range_m.size() == cloud.size(),
            "ColouredCloud: range_m must be empty or have one entry per point");
    // PointXYZRGB is 32 bytes (x y z pad rgb pad...); append a packed float `range` per point.
    pcl::PCLPointCloud2 packed;
    packed.header = blob.header;
    packed.height = 1;
    packed.width = static_cast<uint32_t>(cloud.size());
    packed.is_bigendian = false;
    packed.is_dense = true;
    const char* names[] = {"x", "y", "z", "rgb", "range"};
    for (uint32_t f = 0; f < 5; ++f) {
      pcl::PCLPointField field;
      field.name = names[f];
      field.offset = 4 * f;
      field.datatype = pcl::PCLPointField::FLOAT32;
      field.count = 1;
      packed.fields.push_back(field);
    }
    packed.point_step = 20;
    packed.row_step = packed.point_step * packed.width;
    packed.data.resize(static_cast<std::size_t>(packed.row_step));
    uint32_t offsets[4] = {0, 0, 0, 0};
    for (const pcl::PCLPointField& field : blob.fields) {
      for (int f = 0; f < 4; ++f) {
        if (field.name == names[f]) offsets[f] = field.offset;
      }
    }
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const uint8_t* src = &blob.data[i * blob.point_step];
      uint8_t* dst = &packed.data[i * packed.point_step];
      for (int f = 0; f < 4; ++f) std::memcpy(dst + 4 * f, src + offsets[f], 4);
      std::memcpy(dst + 16, &cloud.range_m[i], 4);
    }
    blob = std::move(packed);
  }
  publish_file(path, [&](const std::string& tmp) {
    pcl::PCDWriter writer;
    if (!blob.data.empty()) return writer.writeBinary(tmp, blob) == 0;
    // PCDWriter refuses (and prints about) an empty cloud; an empty PCD is still a valid file.
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << writer.generateHeaderBinary(blob, Eigen::Vector4f::Zero(),
                                       Eigen::Quaternionf::Identity())
        << "DATA binary\n";
    return static_cast<bool>(out.flush());
  });
}

ColouredCloud load_cloud(const std::string& path) {
  require(std::filesystem::is_regular_file(path), path + ": no such file");
  const std::string ext = std::filesystem::path(path).extension().string();
  require(ext == ".pcd" || ext == ".ply",
          path + ": unknown point cloud extension (expected .pcd or .ply)");
  if (checked_header_points(path, ext == ".pcd") == 0) return {};
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  if (ext == ".pcd") {
    rc = pcl::io::loadPCDFile(path, blob);
  } else if (ext == ".ply") {
    rc = pcl::io::loadPLYFile(path, blob);
  } else {
    throw Error(path + ": unknown point cloud extension (expected .pcd or .ply)");
  }
  require(rc >= 0, path + ": PCL could not read the file");
  bool has_rgb = false;
  const pcl::PCLPointField* range = nullptr;
  for (const pcl::PCLPointField& f : blob.fields) {
    has_rgb = has_rgb || f.name == "rgb" || f.name == "rgba";
    if (f.name == "range" && f.datatype == pcl::PCLPointField::FLOAT32) range = &f;
  }
  pcl::PointCloud<pcl::PointXYZRGB> pc;
  pcl::fromPCLPointCloud2(blob, pc);
  ColouredCloud out;
  out.xyz_m.reserve(pc.size());
  out.bgr.reserve(pc.size());
  for (const pcl::PointXYZRGB& p : pc) {
    out.xyz_m.emplace_back(p.x, p.y, p.z);
    out.bgr.push_back(has_rgb ? cv::Vec3b(p.b, p.g, p.r) : cv::Vec3b(160, 160, 160));
  }
  if (range) {
    out.range_m.resize(pc.size());
    for (std::size_t i = 0; i < pc.size(); ++i) {
      std::memcpy(&out.range_m[i], &blob.data[i * blob.point_step + range->offset], 4);
    }
  }
  return out;
}

}  // namespace svnav
