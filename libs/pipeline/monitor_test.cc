#include "pipeline/monitor.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include <catch2/catch.hpp>
#include <httplib.h>
#include <netinet/in.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/socket.h>
#include <unistd.h>

#include "core/camera_ring.h"
#include "pipeline/stream_codec.h"

namespace stagecap {
namespace {

namespace pb = stream::v1;

struct Fixture {
  const Skeleton& sk = Skeleton::Default();
  std::vector<Camera> cameras = MakeCameraRing(CameraRingOptions{});
  std::mutex mutex;
  std::vector<nlohmann::json> requests;
  std::unique_ptr<MonitorServer> server;

  explicit Fixture(MonitorOptions o = {}) {
    o.listen = o.listen == MonitorOptions{}.listen ? "127.0.0.1:0" : o.listen;
    StreamDescription d;
    d.actor = "alice";
    for (const Camera& c : cameras) d.cameras.push_back(c.name);
    server = std::make_unique<MonitorServer>(
        o, MakeStreamHeader(sk, d), cameras,
        [this](const nlohmann::json& req) {
          std::lock_guard<std::mutex> lock(mutex);
          requests.push_back(req);
          return nlohmann::json{{"ok", true}};
        },
        [] {
          return nlohmann::json{{"published", 3}};
        });
  }

  // A tracked frame whose neck is at (x, 0.1, 1.5), with thumbnails (but none
  // for view `no_image`, as for a view missing from the frameset).
  void Publish(double x, bool thumbnails, int no_image = -1) {
    PipelineOutput out;
    out.frame = static_cast<std::int64_t>(x * 1000);
    out.state = TrackState::kTracking;
    Eigen::VectorXd d = sk.RestPose();
    d(0) = x;
    out.dofs = d;
    out.canonical = sk.CanonicalPositions(sk.ForwardKinematics(d));
    out.views.resize(cameras.size());
    for (size_t i = 0; i < out.views.size(); ++i) {
      PipelineViewOutput& v = out.views[i];
      v.status = ViewStatus::kPresent;
      v.detections.uv[3] = {320, 100};
      v.detections.confidence[3] = 0.9;
      if (thumbnails && static_cast<int>(i) != no_image) {
        v.thumbnail = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 90, 200));
        v.thumbnail_labels = cv::Mat(240, 320, CV_8U, cv::Scalar(3));
      }
    }
    server->Publish(MakeSkeletonFrame(sk, out), out);
  }
};

TEST_CASE("monitor: the page, unknown paths, malformed and oversized requests") {
  Fixture f;
  httplib::Client cli("127.0.0.1", f.server->port());
  auto page = cli.Get("/");
  REQUIRE(page);
  CHECK(page->status == 200);
  CHECK_THAT(page->body, Catch::Contains("stagecap monitor") && Catch::Contains("EventSource"));
  CHECK(cli.Get("/etc/passwd")->status == 404);
  CHECK(cli.Get("/thumb/0.jpg")->status == 404);  // nothing published yet
  CHECK(cli.Get("/thumb/x.jpg")->status == 404);
  CHECK(cli.Post("/", "x", "text/plain")->status == 404);
  auto bad = cli.Post("/api/control", "{not json", "application/json");
  CHECK(bad->status == 400);
  CHECK_THAT(bad->body, Catch::Contains("not JSON"));
  CHECK(cli.Post("/api/control", R"({"cmd": 1})", "application/json")->status == 400);
  auto shutdown = cli.Post("/api/control", R"({"command": "shutdown"})", "application/json");
  CHECK(shutdown->status == 400);
  CHECK_THAT(shutdown->body, Catch::Contains("not offered"));
  CHECK(cli.Post("/api/control", std::string(100 * 1024, ' '), "application/json")->status == 413);
  auto reset = cli.Post("/api/control", R"({"command": "reset"})", "application/json");
  CHECK(reset->status == 200);
  std::lock_guard<std::mutex> lock(f.mutex);
  REQUIRE(f.requests.size() == 1);  // only the good one reached the service
  CHECK(f.requests[0]["command"] == "reset");
}

TEST_CASE("monitor: a token is required off loopback and checked on every request") {
  MonitorOptions open;
  open.listen = "0.0.0.0:0";
  CHECK_THROWS_WITH(Fixture(open), Catch::Contains("monitor.token"));
  MonitorOptions o;
  o.token = "0123456789abcdef";
  Fixture f(o);
  httplib::Client cli("127.0.0.1", f.server->port());
  CHECK(cli.Get("/")->status == 401);
  CHECK(cli.Get("/?token=wrong")->status == 401);
  CHECK(cli.Get("/?token=0123456789abcdef")->status == 200);
  CHECK(cli.Post("/api/control", R"({"command": "reset"})", "application/json")->status == 401);
  httplib::Headers auth = {{"Authorization", "Bearer 0123456789abcdef"}};
  CHECK(cli.Post("/api/control", auth, R"({"command": "reset"})", "application/json")->status ==
        200);
  CHECK(cli.Get("/api/status", auth)->status == 200);
  CHECK_THROWS_WITH(
      [] {
        MonitorOptions busy;
        Fixture a(busy);
        busy.listen = "127.0.0.1:" + std::to_string(a.server->port());
        Fixture b(busy);
      }(),
      Catch::Contains("cannot listen"));
}

TEST_CASE(
    "monitor: events carry the header, frames (the neck) and thumbnails, a stalled client "
    "does not stop them") {
  Fixture f;
  CHECK_FALSE(f.server->WantThumbnails());  // nobody watching
  // A client that connects and never reads, with a tiny receive buffer.
  const int stalled = socket(AF_INET, SOCK_STREAM, 0);
  int small = 1024;
  setsockopt(stalled, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(f.server->port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(connect(stalled, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0);
  const std::string get = "GET /events HTTP/1.1\r\nHost: x\r\n\r\n";
  REQUIRE(write(stalled, get.data(), get.size()) == static_cast<ssize_t>(get.size()));

  std::mutex mutex;
  std::string received;
  std::atomic<bool> done{false};
  std::thread reader([&] {
    httplib::Client cli("127.0.0.1", f.server->port());
    cli.Get("/events", [&](const char* data, size_t n) {
      std::lock_guard<std::mutex> lock(mutex);
      received.append(data, n);
      return !done.load();
    });
  });
  for (int i = 0; i < 100 && f.server->clients() < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(f.server->clients() == 2);
  CHECK(f.server->WantThumbnails());
  CHECK_FALSE(f.server->WantThumbnails());  // at most thumbnail_fps
  // 3 s of frames at 30 fps (the stalled client's buffer fills long before).
  for (int i = 1; i <= 90; ++i) {
    f.Publish(0.01 * i, i % 6 == 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
  }
  done = true;
  f.Publish(0.95, false);  // one more event, so the reader's callback returns
  reader.join();
  close(stalled);
  CHECK_THAT(received, Catch::Contains("event: header") && Catch::Contains("\"alice\""));
  CHECK_THAT(received, Catch::Contains("event: thumbs"));
  CHECK_THAT(received, Catch::Contains("event: status"));
  // The last frame event the reader got before stopping: frames 10 ms
  // apart in x, so its neck x tells which frame it was.
  const size_t last = received.rfind("event: frame");
  REQUIRE(last != std::string::npos);
  const size_t data = received.find("data: ", last);
  const nlohmann::json frame =
      nlohmann::json::parse(received.substr(data + 6, received.find('\n', data) - data - 6));
  const int n = static_cast<int>(frame["frame"].get<std::int64_t>());
  CHECK(n >= 800);  // frames kept coming to the reading client to the end
  Eigen::VectorXd d = f.sk.RestPose();
  d(0) = n / 1000.0;
  const auto joints = f.sk.CanonicalPositions(f.sk.ForwardKinematics(d));
  CHECK(frame["neck"][0].get<double>() == Approx(joints[3].x()).margin(1e-4));
  CHECK(frame["neck"][2].get<double>() == Approx(joints[3].z()).margin(1e-4));
  CHECK(frame["views"][0]["detections"][3][0].get<double>() == Approx(320));
  // The newest thumbnail is a JPEG of the thumbnail's size.
  for (int i = 0; i < 50 && f.server->thumbnails_encoded() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  httplib::Client cli("127.0.0.1", f.server->port());
  auto jpg = cli.Get("/thumb/1.jpg");
  REQUIRE(jpg->status == 200);
  const cv::Mat img = cv::imdecode(std::vector<unsigned char>(jpg->body.begin(), jpg->body.end()),
                                   cv::IMREAD_COLOR);
  CHECK(img.cols == 320);
  CHECK(img.rows == 240);
  auto png = cli.Get("/labels/1.png");
  REQUIRE(png->status == 200);
  const cv::Mat labels = cv::imdecode(
      std::vector<unsigned char>(png->body.begin(), png->body.end()), cv::IMREAD_UNCHANGED);
  CHECK(labels.channels() == 4);
  CHECK(labels.at<cv::Vec4b>(10, 10)[3] > 0);  // label 3 (shirt) is drawn
  CHECK(f.server->bytes_sent() > 0);
}

TEST_CASE("monitor: a view missing from a frameset keeps its thumbnail and labels together") {
  Fixture f;
  std::atomic<bool> done{false};
  std::thread reader([&] {
    httplib::Client cli("127.0.0.1", f.server->port());
    cli.Get("/events", [&](const char*, size_t) { return !done.load(); });
  });
  for (int i = 0; i < 100 && f.server->clients() < 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(f.server->clients() == 1);
  auto encoded = [&](std::int64_t n) {
    for (int i = 0; i < 100 && f.server->thumbnails_encoded() < n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return f.server->thumbnails_encoded() >= n;
  };
  f.Publish(0.1, true);
  REQUIRE(encoded(1));
  // The next thumbnails lack view 1: a page told (by the first thumbs event)
  // that view 1 has labels must still get them, with the image they belong to.
  f.Publish(0.2, true, /*no_image=*/1);
  REQUIRE(encoded(2));
  httplib::Client cli("127.0.0.1", f.server->port());
  CHECK(cli.Get("/labels/1.png")->status == 200);
  CHECK(cli.Get("/thumb/1.jpg")->status == 200);
  CHECK(cli.Get("/labels/0.png")->status == 200);
  done = true;
  f.Publish(0.3, false);  // one more event, so the reader's callback returns
  reader.join();
}

}  // namespace
}  // namespace stagecap
