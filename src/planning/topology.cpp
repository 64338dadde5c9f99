// Topological map from the skeleton of the free space the rover fits in.
//
// OpenCV does the image work (distance transform; Zhang-Suen thinning from opencv_contrib's
// ximgproc); the skeleton-to-graph tracing and the pruning are written here (OpenCV has no
// skeleton graph). Pipeline: distance transform of the free mask -> free cells farther than
// robot_radius_m from any non-free cell -> thinning -> skeleton pixels with one or >= 3
// neighbours are place pixels (adjacent ones grouped into one place), the others are traced
// into links -> prune spurs into corners, merge places inside each other's free disk, contract
// straight corridor places (TopologyParams).
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {
namespace {

struct GNode {
  Eigen::Vector2d pos_px = Eigen::Vector2d::Zero();  // padded-image pixel coordinates
  double radius_px = 0.0;
  bool alive = true;
};

struct GEdge {
  int a = 0, b = 0;
  double length_px = 0.0;
  double min_radius_px = 0.0;
  bool alive = true;
  std::vector<Eigen::Vector2d> via;  // skeleton pixels from a's place to b's (places excluded)
};

// e's skeleton pixels in the direction away from its end `from`.
std::vector<Eigen::Vector2d> via_from(const GEdge& e, int from) {
  std::vector<Eigen::Vector2d> v = e.via;
  if (e.a != from) std::reverse(v.begin(), v.end());
  return v;
}

// first, then `middle`, then second: one path through a removed place.
std::vector<Eigen::Vector2d> joined(std::vector<Eigen::Vector2d> first,
                                    const Eigen::Vector2d& middle,
                                    const std::vector<Eigen::Vector2d>& second) {
  first.push_back(middle);
  first.insert(first.end(), second.begin(), second.end());
  return first;
}

struct Graph {
  std::vector<GNode> nodes;
  std::vector<GEdge> edges;

  std::vector<int> degrees() const {
    std::vector<int> deg(nodes.size(), 0);
    for (const GEdge& e : edges) {
      if (!e.alive) continue;
      ++deg[e.a];
      ++deg[e.b];
    }
    return deg;
  }
};

constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};

// Skeleton -> graph: place pixels (neighbour count != 2) grouped 8-connected into places, the
// chains of two-neighbour pixels between them traced into links.
Graph trace_skeleton(const cv::Mat& skel, const cv::Mat& dist) {
  const int rows = skel.rows, cols = skel.cols;
  auto on = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < cols && y < rows && skel.at<uint8_t>(y, x) != 0;
  };
  cv::Mat count(rows, cols, CV_8UC1, cv::Scalar(0));
  cv::Mat node_px(rows, cols, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      if (!on(x, y)) continue;
      int n = 0;
      for (int i = 0; i < 8; ++i) n += on(x + kDx[i], y + kDy[i]);
      count.at<uint8_t>(y, x) = static_cast<uint8_t>(n);
      if (n != 2) node_px.at<uint8_t>(y, x) = 1;
    }
  // A skeleton component without ends or branch points (a ring round an obstacle): its widest
  // pixel is a place, else the component would have none.
  cv::Mat skel_labels;
  const int n_skel = cv::connectedComponents(skel != 0, skel_labels, 8, CV_32S);
  std::vector<uint8_t> has_node(static_cast<std::size_t>(n_skel), 0);
  std::vector<cv::Point> widest(static_cast<std::size_t>(n_skel), cv::Point(-1, -1));
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      const int l = skel_labels.at<int32_t>(y, x);
      if (l <= 0) continue;
      has_node[l] |= node_px.at<uint8_t>(y, x);
      cv::Point& w = widest[l];
      if (w.x < 0 || dist.at<float>(y, x) > dist.at<float>(w)) w = cv::Point(x, y);
    }
  for (int l = 1; l < n_skel; ++l)
    if (!has_node[l]) node_px.at<uint8_t>(widest[l]) = 1;
  Graph g;
  cv::Mat labels;
  const int n_labels = cv::connectedComponents(node_px, labels, 8, CV_32S);
  g.nodes.resize(static_cast<std::size_t>(std::max(0, n_labels - 1)));
  std::vector<double> best(g.nodes.size(), -1.0);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      const int l = labels.at<int32_t>(y, x);
      if (l <= 0) continue;
      const double d = dist.at<float>(y, x);
      if (d > best[l - 1]) {
        best[l - 1] = d;
        g.nodes[l - 1].pos_px = Eigen::Vector2d(x, y);
        g.nodes[l - 1].radius_px = d;
      }
    }
  cv::Mat visited(rows, cols, CV_8UC1, cv::Scalar(0));
  auto node_of = [&](int x, int y) { return labels.at<int32_t>(y, x) - 1; };
  auto trace_from = [&](int a, int qx, int qy) {
    for (int i = 0; i < 8; ++i) {
      const int sx = qx + kDx[i], sy = qy + kDy[i];
      if (!on(sx, sy)) continue;
      const int b0 = node_of(sx, sy);
      if (b0 >= 0) {
        if (b0 > a) {  // adjacent places: a direct link (added once, from the lower id)
          bool dup = false;
          for (const GEdge& e : g.edges) dup = dup || (e.a == a && e.b == b0 && e.length_px < 2.0);
          if (!dup) {
            const double len = (g.nodes[a].pos_px - g.nodes[b0].pos_px).norm();
            g.edges.push_back({a,
                               b0,
                               std::max(len, 1.0),
                               std::min(g.nodes[a].radius_px, g.nodes[b0].radius_px),
                               true,
                               {}});
          }
        }
        continue;
      }
      if (visited.at<uint8_t>(sy, sx)) continue;
      int px = qx, py = qy, cx = sx, cy = sy;
      double len = std::hypot(cx - px, cy - py);
      double min_r = dist.at<float>(cy, cx);
      int end = -1, ex = cx, ey = cy;
      std::vector<Eigen::Vector2d> via = {Eigen::Vector2d(qx, qy), Eigen::Vector2d(cx, cy)};
      visited.at<uint8_t>(cy, cx) = 1;
      while (true) {
        int nx = -1, ny = -1;
        for (int k = 0; k < 8; ++k) {
          const int tx = cx + kDx[k], ty = cy + kDy[k];
          if (!on(tx, ty) || (tx == px && ty == py)) continue;
          if (node_of(tx, ty) >= 0) {
            if (tx == qx && ty == qy && len < 2.0) continue;  // back to where we started
            nx = tx;
            ny = ty;
            break;
          }
          if (!visited.at<uint8_t>(ty, tx)) {
            nx = tx;
            ny = ty;
          }
        }
        if (nx < 0) break;
        len += std::hypot(nx - cx, ny - cy);
        px = cx;
        py = cy;
        cx = nx;
        cy = ny;
        if (node_of(cx, cy) >= 0) {
          end = node_of(cx, cy);
          ex = cx;
          ey = cy;
          break;
        }
        visited.at<uint8_t>(cy, cx) = 1;
        via.emplace_back(cx, cy);
        min_r = std::min(min_r, static_cast<double>(dist.at<float>(cy, cx)));
      }
      if (end < 0 || end == a) continue;  // a dead chain or a loop back to the same place
      len += (g.nodes[a].pos_px - Eigen::Vector2d(qx, qy)).norm() +
             (g.nodes[end].pos_px - Eigen::Vector2d(ex, ey)).norm();
      via.emplace_back(ex, ey);
      g.edges.push_back({a, end, len, min_r, true, std::move(via)});
    }
  };
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      if (labels.at<int32_t>(y, x) > 0) trace_from(node_of(x, y), x, y);
  return g;
}

// Removes spurs: a link from a junction (degree >= 3) to a dead end shorter than the limit.
bool prune(Graph& g, const TopologyParams& p, double res) {
  const std::vector<int> deg = g.degrees();
  std::vector<int> drop;
  for (std::size_t i = 0; i < g.edges.size(); ++i) {
    const GEdge& e = g.edges[i];
    if (!e.alive) continue;
    int leaf = -1, junction = -1;
    if (deg[e.a] == 1 && deg[e.b] >= 3) {
      leaf = e.a;
      junction = e.b;
    } else if (deg[e.b] == 1 && deg[e.a] >= 3) {
      leaf = e.b;
      junction = e.a;
    }
    if (leaf < 0) continue;
    const double limit =
        std::max(p.min_branch_m / res, p.prune_ratio * g.nodes[junction].radius_px);
    if (e.length_px < limit) drop.push_back(static_cast<int>(i));
  }
  for (int i : drop) {
    GEdge& e = g.edges[i];
    e.alive = false;
    g.nodes[deg[e.a] == 1 ? e.a : e.b].alive = false;
  }
  return !drop.empty();
}

// Merges the two ends of the shortest link that is shorter than merge_ratio * larger radius.
bool merge(Graph& g, const TopologyParams& p) {
  int best = -1;
  for (std::size_t i = 0; i < g.edges.size(); ++i) {
    const GEdge& e = g.edges[i];
    if (!e.alive) continue;
    const double r = std::max(g.nodes[e.a].radius_px, g.nodes[e.b].radius_px);
    if (e.length_px < p.merge_ratio * r && (best < 0 || e.length_px < g.edges[best].length_px))
      best = static_cast<int>(i);
  }
  if (best < 0) return false;
  GEdge& m = g.edges[best];
  m.alive = false;
  const int keep = g.nodes[m.a].radius_px >= g.nodes[m.b].radius_px ? m.a : m.b;
  const int gone = keep == m.a ? m.b : m.a;
  const double via = m.length_px;
  // Equal radii (a room's medial axis is a segment between two such places): the middle.
  if (std::abs(g.nodes[m.a].radius_px - g.nodes[m.b].radius_px) <= 1.5)
    g.nodes[keep].pos_px = 0.5 * (g.nodes[m.a].pos_px + g.nodes[m.b].pos_px);
  g.nodes[gone].alive = false;
  const std::vector<Eigen::Vector2d> keep_to_gone = via_from(m, keep);
  for (GEdge& e : g.edges) {
    if (!e.alive || (e.a != gone && e.b != gone)) continue;
    const int other = e.a == gone ? e.b : e.a;
    if (other == gone || other == keep) {  // a loop once merged
      e.alive = false;
      continue;
    }
    e.via = joined(keep_to_gone, g.nodes[gone].pos_px, via_from(e, gone));
    e.a = keep;
    e.b = other;
    e.length_px += via;
    e.min_radius_px = std::min(e.min_radius_px, m.min_radius_px);
  }
  return true;
}

// Contracts one place with two links that continue straight on (not a room).
bool contract(Graph& g, const TopologyParams& p, double res) {
  const std::vector<int> deg = g.degrees();
  for (std::size_t n = 0; n < g.nodes.size(); ++n) {
    if (!g.nodes[n].alive || deg[n] != 2 || g.nodes[n].radius_px * res >= p.room_radius_m) continue;
    int e1 = -1, e2 = -1;
    for (std::size_t i = 0; i < g.edges.size(); ++i) {
      const GEdge& e = g.edges[i];
      if (!e.alive || (e.a != static_cast<int>(n) && e.b != static_cast<int>(n))) continue;
      (e1 < 0 ? e1 : e2) = static_cast<int>(i);
    }
    if (e1 < 0 || e2 < 0) continue;
    const int a = g.edges[e1].a == static_cast<int>(n) ? g.edges[e1].b : g.edges[e1].a;
    const int b = g.edges[e2].a == static_cast<int>(n) ? g.edges[e2].b : g.edges[e2].a;
    if (a == b) continue;
    const Eigen::Vector2d u = g.nodes[a].pos_px - g.nodes[n].pos_px;
    const Eigen::Vector2d v = g.nodes[b].pos_px - g.nodes[n].pos_px;
    const double angle = std::acos(std::clamp(u.dot(v) / (u.norm() * v.norm() + 1e-12), -1.0, 1.0));
    const double turn_deg = rad_to_deg(kPi - angle);
    if (turn_deg >= p.corner_angle_deg) continue;
    g.edges[e1].alive = g.edges[e2].alive = false;
    g.nodes[n].alive = false;
    g.edges.push_back({a, b, g.edges[e1].length_px + g.edges[e2].length_px,
                       std::min(g.edges[e1].min_radius_px, g.edges[e2].min_radius_px), true,
                       joined(via_from(g.edges[e1], a), g.nodes[n].pos_px,
                              via_from(g.edges[e2], static_cast<int>(n)))});
    return true;
  }
  return false;
}

}  // namespace

const char* to_string(PlaceKind kind) {
  switch (kind) {
    case PlaceKind::Room:
      return "room";
    case PlaceKind::Junction:
      return "junction";
    case PlaceKind::Corner:
      return "corner";
    case PlaceKind::End:
      return "end";
  }
  return "unknown";
}

namespace {

constexpr PlaceKind kAllKinds[] = {PlaceKind::Room, PlaceKind::Junction, PlaceKind::Corner,
                                   PlaceKind::End};

// Place::name: "<kind>_<n>", n counting the places of a kind in id order from 1.
void name_places(TopologicalMap& map) {
  int count[std::size(kAllKinds)] = {};
  for (Place& p : map.places)
    p.name = std::string(to_string(p.kind)) + "_" +
             std::to_string(++count[static_cast<std::size_t>(p.kind)]);
}

}  // namespace

void TopologyParams::validate() const {
  auto n = [](double v) { return std::to_string(v); };
  require(robot_radius_m >= 0.0 && robot_radius_m < 10.0,
          "TopologyParams.robot_radius_m must be in [0, 10), got " + n(robot_radius_m));
  require(prune_ratio >= 0.0 && prune_ratio <= 10.0,
          "TopologyParams.prune_ratio must be in [0, 10], got " + n(prune_ratio));
  require(min_branch_m >= 0.0 && min_branch_m <= 100.0,
          "TopologyParams.min_branch_m must be in [0, 100], got " + n(min_branch_m));
  require(merge_ratio >= 0.0 && merge_ratio <= 10.0,
          "TopologyParams.merge_ratio must be in [0, 10], got " + n(merge_ratio));
  require(corner_angle_deg >= 0.0 && corner_angle_deg <= 180.0,
          "TopologyParams.corner_angle_deg must be in [0, 180], got " + n(corner_angle_deg));
  require(room_radius_m > 0.0 && room_radius_m <= 100.0,
          "TopologyParams.room_radius_m must be in (0, 100], got " + n(room_radius_m));
  require(
      min_isolated_radius_m >= 0.0 && min_isolated_radius_m <= 100.0,
      "TopologyParams.min_isolated_radius_m must be in [0, 100], got " + n(min_isolated_radius_m));
}

const Place* TopologicalMap::find(int id) const {
  for (const Place& p : places)
    if (p.id == id) return &p;
  return nullptr;
}

const Place* TopologicalMap::find(const std::string& name_or_id) const {
  for (const Place& p : places)
    if (p.name == name_or_id) return &p;
  if (name_or_id.empty() || name_or_id.size() > 9 ||
      name_or_id.find_first_not_of("0123456789") != std::string::npos)
    return nullptr;
  return find(std::stoi(name_or_id));
}

int TopologicalMap::degree(int id) const {
  int d = 0;
  for (const Link& l : links) d += (l.from == id) + (l.to == id);
  return d;
}

TopologicalMap build_topology(const cv::Mat& free_mask, double resolution_m,
                              const Eigen::Vector2d& origin_m, const TopologyParams& params) {
  params.validate();
  require(free_mask.type() == CV_8UC1 && !free_mask.empty(),
          "build_topology: free_mask must be a non-empty CV_8UC1");
  require(resolution_m > 0.0 && origin_m.allFinite(),
          "build_topology: resolution must be > 0 and origin finite");
  // A one-cell non-free border: the map's edge bounds the free space.
  cv::Mat bin;
  cv::copyMakeBorder(free_mask != 0, bin, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat dist;
  cv::distanceTransform(bin, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const cv::Mat fits = dist > static_cast<float>(params.robot_radius_m / resolution_m);
  cv::Mat skel;
  cv::ximgproc::thinning(fits, skel, cv::ximgproc::THINNING_ZHANGSUEN);
  Graph g = trace_skeleton(skel, dist);
  // Padded pixel (x, y) is cell (x - 1, y - 1), whose centre is at cell + 0.5.
  auto to_world = [&](const Eigen::Vector2d& q_px) -> Eigen::Vector2d {
    return origin_m + resolution_m * (q_px - Eigen::Vector2d(0.5, 0.5));
  };
  for (int iter = 0; iter < 1000; ++iter) {
    bool changed = false;
    while (prune(g, params, resolution_m)) changed = true;
    while (merge(g, params)) changed = true;
    while (contract(g, params, resolution_m)) changed = true;
    if (!changed) break;
  }
  TopologicalMap map;
  map.resolution_m = resolution_m;
  map.robot_radius_m = params.robot_radius_m;
  std::vector<int> id(g.nodes.size(), -1);
  const std::vector<int> deg = g.degrees();
  for (std::size_t i = 0; i < g.nodes.size(); ++i) {
    if (!g.nodes[i].alive) continue;
    if (deg[i] == 0 && g.nodes[i].radius_px * resolution_m < params.min_isolated_radius_m) continue;
    Place p;
    p.id = static_cast<int>(map.places.size());
    id[i] = p.id;
    p.position_m = to_world(g.nodes[i].pos_px);
    p.free_radius_m = g.nodes[i].radius_px * resolution_m;
    p.kind = p.free_radius_m >= params.room_radius_m ? PlaceKind::Room
             : deg[i] >= 3                           ? PlaceKind::Junction
             : deg[i] == 2                           ? PlaceKind::Corner
                                                     : PlaceKind::End;
    map.places.push_back(p);
  }
  name_places(map);
  for (const GEdge& e : g.edges) {
    if (!e.alive || id[e.a] < 0 || id[e.b] < 0) continue;
    // The skeleton from place to place without detours, simplified to within one pixel.
    std::vector<Eigen::Vector2d> full = {g.nodes[e.a].pos_px};
    full.insert(full.end(), e.via.begin(), e.via.end());
    full.push_back(g.nodes[e.b].pos_px);
    std::vector<cv::Point2f> px;
    double length_px = 0.0;
    for (std::size_t i = 0; i < full.size();) {
      px.emplace_back(static_cast<float>(full[i].x()), static_cast<float>(full[i].y()));
      std::size_t next = i + 1;
      for (std::size_t j = full.size(); j-- > i + 1;)
        if ((full[j] - full[i]).norm() <= 1.5) {
          next = j;
          break;
        }
      if (next < full.size()) length_px += (full[next] - full[i]).norm();
      i = next;
    }
    std::vector<cv::Point2f> simple;
    cv::approxPolyDP(px, simple, 1.0, false);
    Link link{id[e.a], id[e.b], length_px * resolution_m, e.min_radius_px * resolution_m, {}};
    for (const cv::Point2f& q : simple) link.path_m.push_back(to_world(Eigen::Vector2d(q.x, q.y)));
    if (link.from > link.to) {
      std::swap(link.from, link.to);
      std::reverse(link.path_m.begin(), link.path_m.end());
    }
    map.links.push_back(std::move(link));
  }
  return map;
}

TopologicalMap build_topology(const PlanningGrid& grid, const TopologyParams& params) {
  require(grid.cells.type() == CV_8UC1 && !grid.cells.empty(),
          "build_topology: the planning grid is empty");
  const cv::Mat free_mask = grid.cells == PlanningGrid::kFree;
  return build_topology(free_mask, grid.resolution_m, grid.origin_m, params);
}

std::string topology_to_json(const TopologicalMap& map) {
  nlohmann::json j;
  j["format"] = "svnav.topology";
  j["version"] = 1;
  j["frame"] = "world";
  j["resolution_m"] = map.resolution_m;
  j["robot_radius_m"] = map.robot_radius_m;
  j["places"] = nlohmann::json::array();
  for (const Place& p : map.places) {
    j["places"].push_back({{"id", p.id},
                           {"name", p.name},
                           {"kind", to_string(p.kind)},
                           {"x_m", p.position_m.x()},
                           {"y_m", p.position_m.y()},
                           {"free_radius_m", p.free_radius_m},
                           {"degree", map.degree(p.id)}});
  }
  j["links"] = nlohmann::json::array();
  for (const Link& l : map.links) {
    nlohmann::json path = nlohmann::json::array();
    for (const Eigen::Vector2d& q : l.path_m) path.push_back({q.x(), q.y()});
    j["links"].push_back({{"from", l.from},
                          {"to", l.to},
                          {"length_m", l.length_m},
                          {"min_free_radius_m", l.min_free_radius_m},
                          {"path_m", path}});
  }
  return j.dump(1);
}

TopologicalMap topology_from_json(const std::string& text) {
  TopologicalMap map;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    map.resolution_m = j.at("resolution_m").get<double>();
    map.robot_radius_m = j.value("robot_radius_m", map.robot_radius_m);
    for (const auto& p : j.at("places")) {
      Place place;
      place.id = p.at("id").get<int>();
      const std::string kind = p.at("kind").get<std::string>();
      bool known = false;
      for (PlaceKind k : kAllKinds)
        if (kind == to_string(k)) {
          place.kind = k;
          known = true;
        }
      require(known, "unknown place kind '" + kind + "'");
      place.position_m = Eigen::Vector2d(p.at("x_m").get<double>(), p.at("y_m").get<double>());
      place.free_radius_m = p.at("free_radius_m").get<double>();
      place.name = p.value("name", std::string());
      map.places.push_back(place);
    }
    for (const auto& l : j.at("links")) {
      Link link{l.at("from").get<int>(),
                l.at("to").get<int>(),
                l.at("length_m").get<double>(),
                l.at("min_free_radius_m").get<double>(),
                {}};
      if (l.contains("path_m"))
        for (const auto& q : l.at("path_m"))
          link.path_m.emplace_back(q.at(0).get<double>(), q.at(1).get<double>());
      map.links.push_back(std::move(link));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("topology_from_json: malformed topology: ") + e.what());
  }
  bool named = true;
  for (const Place& p : map.places) named = named && !p.name.empty();
  if (!named) name_places(map);  // a file of before names
  for (Link& l : map.links) {
    const Place* a = map.find(l.from);
    const Place* b = map.find(l.to);
    require(a && b, "topology_from_json: a link names a place that does not exist");
    if (l.path_m.empty()) l.path_m = {a->position_m, b->position_m};
  }
  return map;
}

void save_topology_json(const TopologicalMap& map, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    require(static_cast<bool>(out), "save_topology_json: cannot write " + tmp);
    out << topology_to_json(map) << "\n";
    require(static_cast<bool>(out), "save_topology_json: write failed: " + tmp);
  }
  require(std::rename(tmp.c_str(), path.c_str()) == 0,
          "save_topology_json: cannot rename " + tmp + " to " + path);
}

}  // namespace svnav
