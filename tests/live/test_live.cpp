// Live view: parsing, the snapshot store and the server's request handling on loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "svnav/error.hpp"
#include "svnav/live_view.hpp"

#include <httplib.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

using namespace svnav;
using namespace svnav::live;
using json = nlohmann::json;

namespace {

const std::string kToken = "test-token-0123456789";

LiveSnapshot make_snapshot(int64_t sequence) {
  LiveSnapshot s;
  s.frame.sequence = sequence;
  s.frame.decision.action = Action::TurnLeft;
  s.frame.decision.reason = Reason::BlobRight;
  s.frame.T_world_robot = {0.1 * sequence, 0.05 * sequence, 0.0};
  s.frame.timings.total_ms = 5.0 + sequence;
  s.disparity_px16.create(480, 640, CV_16S);
  cv::randu(s.disparity_px16, 0, 100 * 16);
  s.split_column_px = 320;
  s.num_disparities = 176;
  s.latency_ms[0] = 5.0f;
  s.latency_count = 1;
  std::snprintf(s.link.data(), s.link.size(), "up");
  return s;
}

/// A raw loopback connection (for requests httplib's client would not send).
struct RawSocket {
  int fd = -1;
  explicit RawSocket(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
    timeval tv{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawSocket() {
    if (fd >= 0) ::close(fd);
  }
  void send(const std::string& s) const {
    REQUIRE(::send(fd, s.data(), s.size(), 0) == (ssize_t)s.size());
  }
  /// True when the peer closes the connection (recv returns 0) within 5 s.
  bool closed_by_peer() const {
    char buf[4096];
    while (true) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n == 0) return true;
      if (n < 0) return false;
    }
  }
  /// Reads until `needle` appears or the peer closes / 5 s pass.
  std::string read_until(const std::string& needle) const {
    std::string got;
    char buf[4096];
    while (got.find(needle) == std::string::npos) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      got.append(buf, static_cast<std::size_t>(n));
    }
    return got;
  }
};

struct Fixture {
  SnapshotStore store;
  std::atomic<int> stops{0}, goals{0};
  double goal_x = 0, goal_y = 0;
  std::unique_ptr<LiveServer> server;
  std::unique_ptr<httplib::Client> client;

  explicit Fixture(int max_clients = 4, bool with_goal = false, double io_timeout_s = 2.0) {
    LiveServerParams p;
    p.token = kToken;
    p.max_clients = max_clients;
    p.max_fps = 50;
    p.io_timeout_s = io_timeout_s;
    LiveControls c;
    c.stop = [this](const std::string&) {
      ++stops;
      return std::string();
    };
    c.resume = [] { return std::string("cannot resume"); };
    if (with_goal) {
      c.goal = [this](const GoalRequest& g) {
        goal_x = g.x_m;
        goal_y = g.y_m;
        ++goals;
        return std::string();
      };
    }
    server = std::make_unique<LiveServer>(p, store, std::move(c));
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
    client->set_read_timeout(5, 0);
  }
  void publish_and_wait(int64_t sequence) {
    LiveSnapshot s = make_snapshot(sequence);
    const int64_t before = server->stats().frames_encoded;
    store.publish(s);
    for (int i = 0; i < 500 && server->stats().frames_encoded == before; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    REQUIRE(server->stats().frames_encoded > before);
  }
  httplib::Result post(const std::string& path, const std::string& body, const std::string& token) {
    httplib::Headers h;
    if (!token.empty()) h.emplace("X-Svnav-Token", token);
    return client->Post(path.c_str(), h, body, "application/json");
  }
};

}  // namespace

TEST_CASE("parse_serve_address: loopback unless an address is written out", "[live]") {
  ServeAddress a = parse_serve_address("8080");
  CHECK(a.host == "127.0.0.1");
  CHECK(a.port == 8080);
  a = parse_serve_address("0.0.0.0:0");
  CHECK(a.host == "0.0.0.0");
  CHECK(a.port == 0);
  CHECK(parse_serve_address("localhost:9").host == "127.0.0.1");
  for (const char* bad : {"", "abc", "70000", "1.2.3:80", ":80", "host:80", "8080x", "-1",
                          "1.2.3.256:80", "127.0.0.1:", "999999"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(parse_serve_address(bad), Error);
  }
}

TEST_CASE("parse_goal_request accepts coordinates or clear, refuses the rest", "[live]") {
  GoalRequest g = parse_goal_request(R"({"x_m": 1.5, "y_m": -2})");
  CHECK_FALSE(g.clear);
  CHECK(g.x_m == 1.5);
  CHECK(g.y_m == -2.0);
  CHECK(parse_goal_request(R"({"clear": true})").clear);
  for (const char* bad : {"", "{", "[1,2]", "3", R"({"x_m": 1})", R"({"x_m": "1", "y_m": 2})",
                          R"({"x_m": 1e9, "y_m": 0})", R"({"clear": false})", "null"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(parse_goal_request(bad), Error);
  }
}

TEST_CASE("tokens are random and compared in full, params are validated", "[live]") {
  const std::string a = random_token(), b = random_token();
  CHECK(a.size() == 32);
  CHECK(a != b);
  CHECK(token_matches(a, a));
  CHECK_FALSE(token_matches(a, b));
  CHECK_FALSE(token_matches(a.substr(0, 31), a));
  CHECK_FALSE(token_matches("", ""));
  LiveServerParams p;
  CHECK_NOTHROW(p.validate());
  p.token = "short";
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("token"));
  p = {};
  p.max_clients = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("max_clients"));
  p = {};
  p.max_fps = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("max_fps"));
  p = {};
  p.nice = 20;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("nice"));
}

TEST_CASE("server threads lower themselves: SCHED_IDLE, or niced", "[live]") {
  CHECK(parse_server_priority("idle") == ServerPriority::Idle);
  CHECK(parse_server_priority("nice") == ServerPriority::Nice);
  CHECK(parse_server_priority("normal") == ServerPriority::Normal);
  CHECK_THROWS_WITH(parse_server_priority("high"), Catch::Contains("idle, nice or normal"));
  CHECK(std::string(to_string(ServerPriority::Idle)) == "idle");
  // Started niced or under SCHED_IDLE (e.g. by a wrapper): nothing left to lower.
  if (this_thread_priority() != ServerPriority::Normal) return;
  // Each in a thread of its own: a thread cannot raise itself back.
  for (const ServerPriority p :
       {ServerPriority::Normal, ServerPriority::Nice, ServerPriority::Idle}) {
    ServerPriority got = ServerPriority::Normal, seen = ServerPriority::Normal;
    std::thread t([&] {
      got = lower_this_thread(p, 5);
      seen = this_thread_priority();
    });
    t.join();
    CHECK(got == p);
    CHECK(seen == p);
  }
  CHECK(this_thread_priority() == ServerPriority::Normal);  // the caller is untouched
}

TEST_CASE("SnapshotStore: the loop side is asked for a frame only while a consumer waits",
          "[live]") {
  SnapshotStore store;
  bool images = true;
  CHECK_FALSE(store.wanted(&images));  // nobody waits: the loop copies nothing
  CHECK_FALSE(images);
  LiveSnapshot out;
  int64_t sequence = 0;
  for (const bool want_images : {false, true, true}) {
    std::atomic<bool> got{false};
    const int64_t after = out.version;
    std::thread consumer([&] { got = store.take(out, after, 5000, want_images); });
    bool asked = false;
    for (int i = 0; i < 2000 && !(asked = store.wanted(&images)); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    REQUIRE(asked);
    CHECK(images == want_images);
    LiveSnapshot s = make_snapshot(++sequence);
    store.publish(s);
    consumer.join();
    CHECK(got);
    CHECK(out.frame.sequence == sequence);
    CHECK_FALSE(store.wanted());  // answered: nothing more until the consumer asks again
  }
  CHECK_FALSE(store.take(out, out.version, 10));  // a consumer that gave up no longer asks
  CHECK_FALSE(store.wanted());
}

TEST_CASE("SnapshotStore hands over the newest snapshot and never queues", "[live]") {
  SnapshotStore store;
  LiveSnapshot out;
  CHECK_FALSE(store.take(out, 0, 10));  // nothing yet: times out
  for (int i = 1; i <= 3; ++i) {
    LiveSnapshot s = make_snapshot(i);
    store.publish(s);
  }
  REQUIRE(store.take(out, 0, 10));
  CHECK(out.version == 3);
  CHECK(out.frame.sequence == 3);  // the older two were replaced
  CHECK_FALSE(store.take(out, out.version, 10));
  // A consumer waiting in take() is woken by a publish from another thread.
  std::thread producer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    LiveSnapshot s = make_snapshot(7);
    store.publish(s);
  });
  CHECK(store.take(out, 3, 5000));
  producer.join();
  CHECK(out.frame.sequence == 7);
  CHECK_FALSE(store.ended());
  store.mark_ended();
  CHECK(store.ended());
  store.close();
  CHECK_FALSE(store.take(out, 0, 5000));  // returns at once after close
}

TEST_CASE("status_json carries decision, sensors, latency and simulation", "[live]") {
  LiveSnapshot s = make_snapshot(4);
  s.frame.sensors.sonar_mm = {kSonarNoEcho, 250, 900};
  s.extras.collisions = 2;
  s.extras.falls = 0;
  s.extras.sim_distance_m = 1.25;
  const json j = json::parse(status_json(s));
  CHECK(j["action"] == "TURN_LEFT");
  CHECK(j["reason"] == "blob_right");
  CHECK(j["sonar_mm"][0].is_null());
  CHECK(j["sonar_mm"][1] == 250);
  CHECK(j["latency_ms"]["p50"] == Approx(5.0));
  CHECK(j["sim"]["collisions"] == 2);
  CHECK(j["recording"].is_null());
  CHECK(json::parse(status_json(s, 3, 10))["recording"]["index"] == 3);
}

TEST_CASE("server: page, status, frame and map", "[live]") {
  Fixture f;
  auto r = f.client->Get("/");
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(r->get_header_value("Content-Type").find("text/html") == 0);
  CHECK(r->body.find("svnav live view") != std::string::npos);
  r = f.client->Get("/app.js");
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(r->body.find("EventSource") != std::string::npos);
  r = f.client->Get("/api/status");
  REQUIRE(r);
  CHECK(r->status == 503);  // no frame yet

  f.publish_and_wait(5);
  r = f.client->Get("/api/status");
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(json::parse(r->body)["sequence"] == 5);
  r = f.client->Get("/api/frame.jpg");
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(r->get_header_value("Content-Type") == "image/jpeg");
  const cv::Mat img =
      cv::imdecode(std::vector<uchar>(r->body.begin(), r->body.end()), cv::IMREAD_COLOR);
  CHECK(img.cols == 640);
  CHECK(img.rows == 480);
  f.publish_and_wait(6);
  r = f.client->Get("/api/map?since=0&epoch=0");
  REQUIRE(r);
  const json m = json::parse(r->body);
  CHECK(m["total"] == 2);  // two poses 0.11 m apart
  CHECK(m["points"][1][0] == Approx(0.6));
  r = f.client->Get("/api/map?since=1&epoch=" + std::to_string(m["epoch"].get<int>()));
  REQUIRE(r);
  CHECK(json::parse(r->body)["points"].size() == 1);
}

TEST_CASE("server: bad paths, methods, JSON and bodies get 4xx", "[live]") {
  Fixture f(4, true);
  f.publish_and_wait(1);
  const auto status_of = [](const httplib::Result& r) { return r ? r->status : -1; };
  CHECK(status_of(f.client->Get("/nope")) == 404);
  CHECK(status_of(f.client->Get("/../../etc/passwd")) == 404);
  CHECK(status_of(f.client->Get("/api/stop")) == 405);
  CHECK(status_of(f.client->Post("/api/status", "{}", "application/json")) == 405);
  CHECK(status_of(f.client->Get("/api/map?since=x")) == 400);
  CHECK(status_of(f.client->Get("/api/map?since=-3")) == 400);
  CHECK(status_of(f.post("/api/goal", "{not json", kToken)) == 400);
  CHECK(status_of(f.post("/api/goal", "[1,2]", kToken)) == 400);
  CHECK(status_of(f.post("/api/goal", R"({"x_m":1})", kToken)) == 400);
  CHECK(status_of(f.post("/api/seek", R"({"index":1})", kToken)) == 404);  // live: no recording
  CHECK(status_of(f.post("/api/goal", std::string(10000, ' ') + "{}", kToken)) == 413);
  CHECK(f.goals == 0);
  CHECK(status_of(f.post("/api/goal", R"({"x_m":1.5,"y_m":-0.5})", kToken)) == 200);
  CHECK(f.goals == 1);
  CHECK(f.goal_x == 1.5);
  CHECK(f.goal_y == -0.5);
  CHECK(status_of(f.post("/api/resume", "{}", kToken)) == 409);  // the control said why not
  // Garbage on the socket: a 400 answer, and the server goes on.
  RawSocket raw(f.server->port());
  raw.send("THIS IS NOT HTTP\r\n\r\n");
  CHECK(raw.read_until("\r\n\r\n").find(" 400 ") != std::string::npos);
  CHECK(status_of(f.client->Get("/api/status")) == 200);
}

TEST_CASE("server: control endpoints need the token", "[live]") {
  Fixture f(4, true);
  const auto status_of = [](const httplib::Result& r) { return r ? r->status : -1; };
  CHECK(status_of(f.post("/api/stop", "{}", "")) == 403);
  CHECK(status_of(f.post("/api/stop", "{}", "wrong-token-0123456789")) == 403);
  CHECK(status_of(f.post("/api/stop", "{}", kToken.substr(0, 10))) == 403);
  CHECK(status_of(f.post("/api/goal", R"({"x_m":1,"y_m":1})", "")) == 403);
  CHECK(status_of(f.post("/api/resume", "{}", "")) == 403);
  CHECK(f.stops == 0);
  CHECK(f.goals == 0);
  CHECK(f.server->stats().forbidden == 5);
  CHECK(status_of(f.post("/api/stop", "{}", kToken)) == 200);
  CHECK(f.stops == 1);
  CHECK(f.server->token() == kToken);
}

TEST_CASE("server: event streams, the client limit and slow clients", "[live]") {
  Fixture f(2, false, 0.5);
  f.publish_and_wait(1);
  const std::string get_events = "GET /api/events HTTP/1.1\r\nHost: t\r\n\r\n";
  RawSocket a(f.server->port()), b(f.server->port());
  a.send(get_events);
  b.send(get_events);
  CHECK(a.read_until("data: {").find("event: status") != std::string::npos);
  CHECK(b.read_until("\r\n\r\n").find(" 200 ") != std::string::npos);
  {
    RawSocket c(f.server->port());  // one too many
    c.send(get_events);
    CHECK(c.read_until("\r\n\r\n").find(" 503 ") != std::string::npos);
  }
  CHECK(f.server->stats().rejected_clients == 1);
  CHECK(f.server->stats().clients == 2);
  // `a` and `b` stop reading. Slow senders (half a request, then nothing) take more threads.
  std::vector<std::unique_ptr<RawSocket>> slow;
  for (int i = 0; i < 6; ++i) {
    slow.push_back(std::make_unique<RawSocket>(f.server->port()));
    slow.back()->send("GET /api/status HTTP/1.1\r\nHo");
  }
  // The loop side goes on publishing, the encoder on encoding, other clients get answers.
  const int64_t encoded = f.server->stats().frames_encoded;
  for (int i = 2; i < 40; ++i) {
    LiveSnapshot s = make_snapshot(i);
    f.store.publish(s);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  auto r = f.client->Get("/api/status");
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(f.server->stats().frames_encoded > encoded);
  // The slow senders were dropped after io_timeout_s: the server closed their sockets.
  for (auto& s : slow) CHECK(s->closed_by_peer());
  // A stream whose page went away frees its place (noticed at its next write).
  ::close(b.fd);
  b.fd = -1;
  for (int i = 0; i < 400 && f.server->stats().clients > 1; ++i) {
    LiveSnapshot s = make_snapshot(100 + i);
    f.store.publish(s);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(f.server->stats().clients == 1);
  RawSocket d(f.server->port());
  d.send(get_events);
  CHECK(d.read_until("\r\n\r\n").find(" 200 ") != std::string::npos);
}

TEST_CASE("server: a recording seeks with the slider, refuses controls", "[live]") {
  LiveRecording rec;
  rec.frames = 3;
  rec.trajectory_m = {{0, 0}, {1, 0}, {2, 0}};
  std::atomic<int> loads{0};
  rec.load = [&loads](int64_t index, LiveSnapshot& out, std::vector<uchar>& jpeg) {
    out = make_snapshot(100 + index);
    if (index == 2) jpeg = {0xff, 0xd8, 0xff, 0xd9};  // pre-encoded view is served as it is
    ++loads;
  };
  LiveServerParams p;
  p.token = kToken;
  LiveServer server(p, std::move(rec));
  httplib::Client c("127.0.0.1", server.port());
  const auto status = [&] {
    for (int i = 0; i < 200; ++i) {
      auto r = c.Get("/api/status");
      if (r && r->status == 200) return json::parse(r->body);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL("no status");
    return json();
  };
  CHECK(status()["recording"]["frames"] == 3);
  CHECK(status()["sequence"] == 100);
  auto r = c.Post("/api/seek", R"({"index": 2})", "application/json");
  REQUIRE(r);
  CHECK(r->status == 200);
  json s;
  for (int i = 0; i < 200 && (s = status())["sequence"] != 102; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(s["recording"]["index"] == 2);
  r = c.Get("/api/frame.jpg");
  REQUIRE(r);
  CHECK(r->body.size() == 4);
  for (const char* bad : {R"({"index": 3})", R"({"index": -1})", R"({"index": "1"})", "{"}) {
    CAPTURE(bad);
    r = c.Post("/api/seek", bad, "application/json");
    REQUIRE(r);
    CHECK(r->status == 400);
  }
  r = c.Get("/api/map?since=0&epoch=1");
  REQUIRE(r);
  CHECK(json::parse(r->body)["total"] == 3);
  httplib::Headers h{{"X-Svnav-Token", kToken}};
  r = c.Post("/api/stop", h, "{}", "application/json");
  REQUIRE(r);
  CHECK(r->status == 501);  // a recording has no robot to stop
  r = c.Post("/api/stop", "{}", "application/json");
  REQUIRE(r);
  CHECK(r->status == 403);
}

TEST_CASE("server: no decision view is drawn while nobody watches", "[live]") {
  Fixture f;
  for (int i = 1; i <= 5; ++i) f.publish_and_wait(i);
  CHECK(f.server->stats().frames_encoded == 5);
  CHECK(f.server->stats().frames_rendered == 1);  // the first one, then nobody asked
  RawSocket page(f.server->port());
  page.send("GET /api/events HTTP/1.1\r\nHost: t\r\n\r\n");
  REQUIRE(page.read_until("data: {").find("event: status") != std::string::npos);
  f.publish_and_wait(6);
  f.publish_and_wait(7);
  CHECK(f.server->stats().frames_rendered == 3);  // a page is open: every frame is drawn
  LiveSnapshot without = make_snapshot(8);
  without.images = false;  // the loop side did not copy this frame's images
  const int64_t before = f.server->stats().frames_encoded;
  f.store.publish(without);
  for (int i = 0; i < 500 && f.server->stats().frames_encoded == before; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CHECK(f.server->stats().frames_encoded == before + 1);  // its status goes out
  CHECK(f.server->stats().frames_rendered == 3);          // but no view from stale images
}

TEST_CASE("server: the encoder asks for images only while someone watches, at SCHED_IDLE",
          "[live]") {
  Fixture f;
  const auto wait_wanted = [&](bool& images) {
    for (int i = 0; i < 1000; ++i) {
      if (f.store.wanted(&images)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  };
  bool images = true;
  REQUIRE(wait_wanted(images));
  CHECK_FALSE(images);  // nobody watches: status only, the loop never copies the images
  CHECK(f.server->stats().encoder_priority == ServerPriority::Idle);
  RawSocket page(f.server->port());
  page.send("GET /api/events HTTP/1.1\r\nHost: t\r\n\r\n");
  for (int i = 0; i < 500 && f.server->stats().clients == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  REQUIRE(f.server->stats().clients == 1);
  f.publish_and_wait(1);  // answers the status-only request; the next one asks for images
  for (int i = 0; i < 1000 && !(wait_wanted(images) && images); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  CHECK(images);
  // The request threads keep the caller's scheduling (a Stop is served at once).
  CHECK(f.server->stats().request_priority == this_thread_priority());
}
