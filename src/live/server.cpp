// Live view: the HTTP server (cpp-httplib), its encoder thread and the request handling.
//
// Threads: httplib's listener and its pool of max_clients + 4 request threads; one encoder
// thread (SCHED_IDLE by default: LiveServerParams::priority) that takes the newest snapshot from
// the store at most max_fps times a second, renders and JPEG-encodes it once for every client
// and serialises its status. Request threads only copy a shared_ptr to what the encoder
// produced, so a slow client costs its own thread (until the socket timeout drops it) and never
// the loop or the other clients.
// svnav's headers (Eigen) first: httplib.h pulls in system headers whose macros break Eigen.
#include "svnav/error.hpp"
#include "svnav/live_view.hpp"

#include <httplib.h>
#include <time.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace svnav::live {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

/// What the encoder made of one snapshot; shared read-only by the request threads.
struct Encoded {
  int64_t epoch = 0;   ///< 1, 2, ... per encode
  std::string status;  ///< status_json
  /// The decision view (shared with the previous Encoded while nobody looks at it).
  std::shared_ptr<const std::vector<uchar>> jpeg;
};

void set_error(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", message}}.dump() + "\n", "application/json");
}

bool is_control_path(const std::string& path) {
  return path == "/api/stop" || path == "/api/resume" || path == "/api/goal";
}

}  // namespace

struct LiveServer::Impl {
  LiveServerParams params;
  SnapshotStore* store = nullptr;
  LiveControls controls;
  std::optional<LiveRecording> recording;
  std::string token;

  httplib::Server http;
  std::thread listener, encoder;
  int port = 0;
  std::atomic<bool> stopping{false};

  std::mutex mutex;  // guards the fields below
  std::condition_variable encoded_changed;
  std::shared_ptr<const Encoded> encoded;
  std::vector<cv::Point2d> trajectory;
  int64_t map_epoch = 1;  ///< changes when the trajectory is thinned (clients start again)
  std::optional<Pose2D> pose, true_pose;
  std::optional<cv::Point2d> goal;
  std::vector<cv::Point2d> path;
  std::shared_ptr<const std::vector<uchar>> grid_png;  ///< render_grid of the newest grid
  LiveGrid grid_meta;                                  ///< its version, origin, size (no pixels)
  LiveServerStats stats;
  std::condition_variable seek_changed;
  int64_t seek_index = 0, seek_request = 0;

  void start();
  void encode_loop();
  void publish_grid(const LiveGrid& g, cv::Mat& bgra);
  void publish_encoded(const LiveSnapshot& s, cv::Mat& view, int64_t index,
                       std::vector<uchar>* jpeg = nullptr);
  void routes();
  void events(const httplib::Request& req, httplib::Response& res);
  void control(const httplib::Request& req, httplib::Response& res);
  void map(const httplib::Request& req, httplib::Response& res);
  void seek(const httplib::Request& req, httplib::Response& res);
  std::atomic<int64_t> last_frame_request{INT64_MIN / 2};  ///< steady clock ticks
  int64_t frames_rendered = 0;                             ///< encoder thread only
  /// A page is open (event stream) or a frame was fetched in the last 2 s.
  bool watched() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (recording || stats.clients > 0) return true;
    }
    return Clock::now().time_since_epoch().count() - last_frame_request.load() <
           std::chrono::duration_cast<Clock::duration>(std::chrono::seconds(2)).count();
  }
  std::shared_ptr<const Encoded> current() {
    std::lock_guard<std::mutex> lock(mutex);
    return encoded;
  }
};

void LiveServer::Impl::publish_encoded(const LiveSnapshot& s, cv::Mat& view, int64_t index,
                                       std::vector<uchar>* jpeg) {
  auto e = std::make_shared<Encoded>();
  const std::shared_ptr<const Encoded> previous = current();
  // Nobody watching (no event stream, no frame fetched for 2 s), or a snapshot without its
  // images: keep the last view and spare the CPU the annotation and the JPEG; status and map go
  // on.
  if (jpeg && !jpeg->empty()) {
    e->jpeg = std::make_shared<const std::vector<uchar>>(*jpeg);
  } else if ((!watched() || !s.images) && previous && previous->jpeg) {
    e->jpeg = previous->jpeg;
  } else {
    auto bytes = std::make_shared<std::vector<uchar>>();
    render_view(s, view);
    cv::imencode(".jpg", view, *bytes, {cv::IMWRITE_JPEG_QUALITY, params.jpeg_quality});
    e->jpeg = std::move(bytes);
    ++frames_rendered;
  }
  e->status = status_json(s, index, recording ? recording->frames : 0);
  timespec cpu{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
  std::lock_guard<std::mutex> lock(mutex);
  stats.encoder_cpu_s = cpu.tv_sec + 1e-9 * cpu.tv_nsec;
  e->epoch = (encoded ? encoded->epoch : 0) + 1;
  encoded = std::move(e);
  ++stats.frames_encoded;
  stats.frames_rendered = frames_rendered;
  pose = s.frame.T_world_robot;
  true_pose = s.extras.true_pose;
  goal = s.extras.goal_m;
  path = s.extras.path_m;
  if (!recording) {
    const cv::Point2d p(s.frame.T_world_robot.x_m, s.frame.T_world_robot.y_m);
    if (trajectory.empty() || cv::norm(p - trajectory.back()) >= params.map_min_step_m) {
      trajectory.push_back(p);
    }
    if (static_cast<int>(trajectory.size()) > params.max_map_points) {  // keep every 2nd
      std::size_t k = 0;
      for (std::size_t i = 0; i < trajectory.size(); i += 2) trajectory[k++] = trajectory[i];
      trajectory.resize(k);
      ++map_epoch;
    }
  }
  encoded_changed.notify_all();
}

void LiveServer::Impl::publish_grid(const LiveGrid& g, cv::Mat& bgra) {
  render_grid(g, bgra);
  auto png = std::make_shared<std::vector<uchar>>();
  cv::imencode(".png", bgra, *png);
  std::lock_guard<std::mutex> lock(mutex);
  grid_png = std::move(png);
  grid_meta.version = g.version;
  grid_meta.origin_m = g.origin_m;
  grid_meta.resolution_m = g.resolution_m;
  grid_meta.log_odds = cv::Mat(g.log_odds.size(), CV_8U, cv::Scalar(0));  // size only
  ++stats.grids_encoded;
}

void LiveServer::Impl::encode_loop() {
  // This thread only yields to the loop (SCHED_IDLE by default); failure (e.g. a sandbox)
  // leaves it as it is.
  const ServerPriority got = lower_this_thread(params.priority, params.nice);
  {
    std::lock_guard<std::mutex> lock(mutex);
    stats.encoder_priority = got;
  }
  LiveSnapshot snap;
  cv::Mat view;
  std::vector<uchar> jpeg;
  LiveGrid grid;
  cv::Mat grid_bgra;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / params.max_fps));
  auto next = Clock::now();
  bool ended_sent = false;
  try {
    while (!stopping.load()) {
      if (recording) {
        int64_t index = 0;
        {
          std::unique_lock<std::mutex> lock(mutex);
          seek_changed.wait_for(lock, std::chrono::milliseconds(200), [&] {
            return stopping.load() || seek_request != seek_index || !encoded;
          });
          if (stopping.load()) break;
          if (encoded && seek_request == seek_index) continue;
          seek_index = seek_request;
          index = seek_index;
        }
        jpeg.clear();
        if (recording->frames > 0) recording->load(index, snap, jpeg);
        snap.version = index + 1;
        publish_encoded(snap, view, index, &jpeg);
        continue;
      }
      std::this_thread::sleep_until(next);
      // Ask the loop for the images only while someone watches the decision view.
      if (store->take(snap, snap.version, 200, watched())) {
        if (store->take_grid(grid)) publish_grid(grid, grid_bgra);
        publish_encoded(snap, view, 0);
        next = std::max(next + period, Clock::now());
      } else if (store->ended() && !ended_sent && snap.version > 0) {
        snap.extras.run_ended = true;
        publish_encoded(snap, view, 0);
        ended_sent = true;
      }
    }
  } catch (const std::exception&) {
    // A snapshot that cannot be rendered or encoded: the page keeps the last one; the loop and
    // the request threads go on. Nothing else can fail here.
  }
}

void LiveServer::Impl::events(const httplib::Request&, httplib::Response& res) {
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (stats.clients >= params.max_clients) {
      ++stats.rejected_clients;
      set_error(res, 503,
                "too many live views open (max " + std::to_string(params.max_clients) + ")");
      return;
    }
    ++stats.clients;
  }
  auto last = std::make_shared<int64_t>(0);
  res.set_header("Cache-Control", "no-store");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, last](size_t, httplib::DataSink& sink) {
        std::shared_ptr<const Encoded> e;
        {
          std::unique_lock<std::mutex> lock(mutex);
          encoded_changed.wait_for(lock, std::chrono::seconds(1), [&] {
            return stopping.load() || (encoded && encoded->epoch != *last);
          });
          if (stopping.load()) return false;
          if (encoded && encoded->epoch != *last) e = encoded;
        }
        if (!e) {
          static const std::string keepalive = ": keepalive\n\n";
          return sink.write(keepalive.data(), keepalive.size());
        }
        *last = e->epoch;
        const std::string msg = "event: status\ndata: " + e->status + "\n\n";
        return sink.write(msg.data(), msg.size());  // false (slow or gone client): closed
      },
      [this](bool) {
        std::lock_guard<std::mutex> lock(mutex);
        --stats.clients;
      });
}

void LiveServer::Impl::control(const httplib::Request& req, httplib::Response& res) {
  std::string outcome;
  if (req.path == "/api/goal") {
    if (!controls.goal) return set_error(res, 501, "goals are not supported by this run");
    GoalRequest goal;
    try {
      goal = parse_goal_request(req.body);
    } catch (const Error& e) {
      return set_error(res, 400, std::string("bad goal request: ") + e.what());
    }
    outcome = controls.goal(goal);
  } else if (req.path == "/api/stop") {
    if (!controls.stop) return set_error(res, 501, "stop is not supported by this server");
    outcome = controls.stop("live view");
  } else {
    if (!controls.resume) return set_error(res, 501, "resume is not supported by this run");
    outcome = controls.resume();
  }
  if (!outcome.empty()) return set_error(res, 409, outcome);
  {
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.control_requests;
  }
  res.set_content(json{{"ok", true}}.dump() + "\n", "application/json");
}

void LiveServer::Impl::map(const httplib::Request& req, httplib::Response& res) {
  int64_t since = 0, epoch = 0;
  try {
    if (req.has_param("since")) since = std::stoll(req.get_param_value("since"));
    if (req.has_param("epoch")) epoch = std::stoll(req.get_param_value("epoch"));
  } catch (const std::exception&) {
    return set_error(res, 400, "since and epoch must be integers");
  }
  if (since < 0) return set_error(res, 400, "since must be >= 0");
  json j;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const std::vector<cv::Point2d>& t = recording ? recording->trajectory_m : trajectory;
    const int64_t total = static_cast<int64_t>(t.size());
    const int64_t e = recording ? 1 : map_epoch;
    if (epoch != e || since > total) since = 0;
    const int64_t end = std::min(total, since + 5000);  // at most 5000 points per answer
    json points = json::array();
    for (int64_t i = since; i < end; ++i) {
      points.push_back(
          {std::round(t[i].x * 1000.0) / 1000.0, std::round(t[i].y * 1000.0) / 1000.0});
    }
    const auto pose_j = [](const std::optional<Pose2D>& p) {
      return p ? json{p->x_m, p->y_m, p->theta_rad} : json(nullptr);
    };
    json path_j = json::array();
    for (const cv::Point2d& q : path) path_j.push_back({q.x, q.y});
    json grid_j = nullptr;
    if (grid_meta.version > 0) {
      grid_j = {{"version", grid_meta.version},
                {"origin_m", {grid_meta.origin_m.x, grid_meta.origin_m.y}},
                {"resolution_m", grid_meta.resolution_m},
                {"cols", grid_meta.log_odds.cols},
                {"rows", grid_meta.log_odds.rows}};
    }
    j = {{"epoch", e},
         {"path", path_j},
         {"grid", grid_j},
         {"from", since},
         {"total", total},
         {"points", points},
         {"pose", pose_j(pose)},
         {"true_pose", pose_j(true_pose)},
         {"goal", goal ? json{goal->x, goal->y} : json(nullptr)}};
  }
  res.set_header("Cache-Control", "no-store");
  res.set_content(j.dump(), "application/json");
}

void LiveServer::Impl::seek(const httplib::Request& req, httplib::Response& res) {
  if (!recording) return set_error(res, 404, "seek is only for recorded runs (svnav-view)");
  const json j = json::parse(req.body, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("index") ||
      !j["index"].is_number_integer()) {
    return set_error(res, 400, "the body must be {\"index\": N}");
  }
  const int64_t index = j["index"].get<int64_t>();
  if (index < 0 || index >= recording->frames) {
    return set_error(res, 400, "index out of range 0.." + std::to_string(recording->frames - 1));
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    seek_request = index;
  }
  seek_changed.notify_all();
  res.set_content(json{{"ok", true}}.dump() + "\n", "application/json");
}

void LiveServer::Impl::routes() {
  http.new_task_queue = [n = params.max_clients + 4] { return new httplib::ThreadPool(n); };
  const auto secs = static_cast<time_t>(params.io_timeout_s);
  const auto usecs = static_cast<time_t>((params.io_timeout_s - secs) * 1e6);
  http.set_read_timeout(secs, usecs);
  http.set_write_timeout(secs, usecs);
  http.set_keep_alive_timeout(std::max<time_t>(1, secs));
  http.set_payload_max_length(static_cast<size_t>(params.max_body_bytes));
  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    // Noted once per request thread (for the stats).
    thread_local const ServerPriority priority = this_thread_priority();
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.requests;
      stats.request_priority = priority;
    }
    if (req.method == "POST" && is_control_path(req.path) &&
        !token_matches(req.get_header_value("X-Svnav-Token"), token)) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++stats.forbidden;
      }
      set_error(res, 403, "missing or wrong X-Svnav-Token (printed when the server started)");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  http.set_exception_handler([](const httplib::Request&, httplib::Response& res,
                                std::exception_ptr) { set_error(res, 500, "internal error"); });
  http.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    set_error(res, res.status,
              res.status == 404   ? "no such page"
              : res.status == 413 ? "request body too large"
                                  : "bad request");
  });

  for (const char* path : {"/", "/app.js", "/style.css"}) {
    http.Get(path, [](const httplib::Request& req, httplib::Response& res) {
      std::string mime;
      const std::string* body = page_asset(req.path, mime);
      res.set_content(*body, mime.c_str());
    });
  }
  http.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
    const auto e = current();
    if (!e) return set_error(res, 503, "no frame yet");
    res.set_header("Cache-Control", "no-store");
    res.set_content(e->status, "application/json");
  });
  http.Get("/api/frame.jpg", [this](const httplib::Request&, httplib::Response& res) {
    const auto e = current();
    if (!e) return set_error(res, 503, "no frame yet");
    res.set_header("Cache-Control", "no-store");
    last_frame_request.store(Clock::now().time_since_epoch().count());
    res.set_content(reinterpret_cast<const char*>(e->jpeg->data()), e->jpeg->size(), "image/jpeg");
  });
  http.Get("/api/grid.png", [this](const httplib::Request&, httplib::Response& res) {
    std::shared_ptr<const std::vector<uchar>> png;
    {
      std::lock_guard<std::mutex> lock(mutex);
      png = grid_png;
    }
    if (!png) return set_error(res, 404, "no occupancy grid (planning is off)");
    res.set_header("Cache-Control", "no-store");
    res.set_content(reinterpret_cast<const char*>(png->data()), png->size(), "image/png");
  });
  http.Get("/api/events",
           [this](const httplib::Request& req, httplib::Response& res) { events(req, res); });
  http.Get("/api/map",
           [this](const httplib::Request& req, httplib::Response& res) { map(req, res); });
  for (const char* path : {"/api/stop", "/api/resume", "/api/goal"}) {
    http.Post(path,
              [this](const httplib::Request& req, httplib::Response& res) { control(req, res); });
    http.Get(path, [](const httplib::Request&, httplib::Response& res) {
      set_error(res, 405, "use POST");
    });
  }
  http.Post("/api/seek",
            [this](const httplib::Request& req, httplib::Response& res) { seek(req, res); });
  for (const char* path : {"/", "/app.js", "/style.css", "/api/status", "/api/frame.jpg",
                           "/api/events", "/api/map", "/api/grid.png"}) {
    http.Post(path, [](const httplib::Request&, httplib::Response& res) {
      set_error(res, 405, "use GET");
    });
  }
}

void LiveServer::Impl::start() {
  params.validate();
  // httplib writes with plain send(): a page closed mid-answer raises SIGPIPE, whose default
  // action ends the process. Ignore it unless the host installed a handler of its own.
  struct sigaction old {};
  if (sigaction(SIGPIPE, nullptr, &old) == 0 && old.sa_handler == SIG_DFL) {
    std::signal(SIGPIPE, SIG_IGN);
  }
  token = params.token.empty() ? random_token() : params.token;
  routes();
  const std::string& host = params.address.host;
  if (params.address.port == 0) {
    port = http.bind_to_any_port(host);
    require(port > 0, "live view: cannot bind " + host + " to a free port");
  } else {
    require(http.bind_to_port(host, params.address.port),
            "live view: cannot bind " + host + ":" + std::to_string(params.address.port) +
                " (in use, or not an address of this machine)");
    port = params.address.port;
  }
  // OpenCV's worker threads (TBB) can be made by the first thread that runs a parallel region,
  // and a new thread inherits its maker's scheduling: start them here, on the caller's thread,
  // so that the encoder's lowered priority never reaches the workers the loop's own parallel
  // regions use.
  cv::parallel_for_(cv::Range(0, 64), [](const cv::Range&) {});
  encoder = std::thread([this] { encode_loop(); });
  // The listener and the request threads keep the caller's scheduling: they do little work
  // (they send what the encoder made), and a Stop must be served within a loop period even
  // while the loop keeps every core busy, where a SCHED_IDLE thread would wait.
  listener = std::thread([this] { http.listen_after_bind(); });
  // stop() only ends a server that is listening: wait for it (a few ms).
  for (int i = 0; i < 500 && !http.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

LiveServer::LiveServer(const LiveServerParams& params, SnapshotStore& store, LiveControls controls)
    : impl_(std::make_unique<Impl>()) {
  impl_->params = params;
  impl_->store = &store;
  impl_->controls = std::move(controls);
  impl_->start();
}

LiveServer::LiveServer(const LiveServerParams& params, LiveRecording recording)
    : impl_(std::make_unique<Impl>()) {
  require(recording.frames >= 0 && (recording.frames == 0 || recording.load),
          "live view: a recording needs a frame loader");
  impl_->params = params;
  impl_->recording = std::move(recording);
  impl_->start();
}

LiveServer::~LiveServer() {
  stop();
}

void LiveServer::stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);  // wake the streams and the encoder
  }
  impl_->encoded_changed.notify_all();
  impl_->seek_changed.notify_all();
  if (impl_->store) impl_->store->close();
  impl_->http.stop();
  if (impl_->listener.joinable()) impl_->listener.join();
  if (impl_->encoder.joinable()) impl_->encoder.join();
}

int LiveServer::port() const {
  return impl_->port;
}

const std::string& LiveServer::token() const {
  return impl_->token;
}

std::string LiveServer::url() const {
  return "http://" + impl_->params.address.host + ":" + std::to_string(impl_->port) + "/";
}

LiveServerStats LiveServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace svnav::live
