#include "pipeline/node_link.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <random>
#include <thread>

#include <catch2/catch.hpp>
#include <zmq.hpp>

#include "pipeline/subscriber.h"
#include "stagecap_node.pb.h"

namespace stagecap {
namespace {

namespace pb = node::v1;

template <typename F>
bool WaitFor(F done, double seconds = 5.0) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int>(seconds * 1000));
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

TEST_CASE("clock offset: the least-delay sample's offset, and a jump restarts the estimate") {
  const TimestampNs offset = 5'000'000;  // fusion = node + 5 ms
  std::mt19937 rng(3);
  std::uniform_int_distribution<TimestampNs> up(100'000, 3'000'000), down(100'000, 1'000'000);
  ClockOffsetEstimator e(32);
  CHECK_FALSE(e.valid());
  TimestampNs node = 1'000'000'000;
  for (int i = 0; i < 40; ++i) {
    const TimestampNs t0 = node, t1 = t0 + offset + up(rng), t2 = t1 + 20'000;
    const TimestampNs t3 = t2 - offset + down(rng);
    CHECK_FALSE(e.AddSample(t0, t1, t2, t3));
    node += 250'000'000;
  }
  // The error of a sample is half its delay asymmetry: at most ~1.5 ms here.
  CHECK(std::llabs(e.offset_ns() - offset) < 1'500'000);
  // One sample with 50 us each way: exact within 1 us.
  e.AddSample(node, node + offset + 50'000, node + offset + 60'000, node + 110'000);
  CHECK(std::llabs(e.offset_ns() - offset) < 1'000);
  CHECK(e.delay_ns() == 100'000);
  // A badly delayed sample (300 ms up) is no jump: its error bound exceeds it.
  node += 250'000'000;
  CHECK_FALSE(e.AddSample(node, node + offset + 300'000'000, node + offset + 300'010'000,
                          node + 300'020'000));
  CHECK(std::llabs(e.offset_ns() - offset) < 1'000);
  // The node's clock steps back 400 ms: the next sample says so.
  const TimestampNs jumped = offset + 400'000'000;
  node += 250'000'000;
  CHECK(e.AddSample(node, node + jumped + 200'000, node + jumped + 210'000, node + 400'000));
  CHECK(e.jumps() == 1);
  CHECK(std::llabs(e.offset_ns() - jumped) < 100'000);
}

NodesConfig TwoNodes() {
  NodesConfig n;
  n.endpoint = "tcp://127.0.0.1:*";
  n.segment_timeout_ms = 300;
  n.node_timeout_s = 1.0;
  n.capture = {{"a", {"cam_0", "cam_1"}, 8}, {"b", {"cam_2"}, 8}};
  return n;
}

const std::vector<std::string> kCameras = {"cam_0", "cam_1", "cam_2"};

// A DEALER of our own, for messages a CaptureLink would never send.
struct RawNode {
  zmq::context_t context{1};
  zmq::socket_t socket{context, zmq::socket_type::dealer};
  RawNode(const std::string& name, const std::string& endpoint) {
    socket.set(zmq::sockopt::routing_id, name);
    socket.set(zmq::sockopt::linger, 0);
    socket.connect(endpoint);
  }
  void Send(const pb::NodeMessage& m) { socket.send(zmq::buffer(m.SerializeAsString())); }
  void SendBytes(const std::string& b) { socket.send(zmq::buffer(b)); }
  std::optional<pb::NodeMessage> Receive(double seconds = 3.0) {
    zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&item, 1, std::chrono::milliseconds(static_cast<int>(seconds * 1000))) <= 0)
      return std::nullopt;
    zmq::message_t msg;
    if (!socket.recv(msg)) return std::nullopt;
    pb::NodeMessage m;
    if (!m.ParseFromArray(msg.data(), static_cast<int>(msg.size()))) return std::nullopt;
    return m;
  }
  // The first HelloReply within the time (skipping other messages).
  std::optional<pb::HelloReply> HelloReply() {
    for (int i = 0; i < 20; ++i) {
      std::optional<pb::NodeMessage> m = Receive();
      if (!m) return std::nullopt;
      if (m->has_hello_reply()) return m->hello_reply();
    }
    return std::nullopt;
  }
};

pb::NodeMessage Hello(const std::string& node, const std::vector<std::string>& cameras,
                      std::uint32_t version = kNodeProtocolVersion) {
  pb::NodeMessage m;
  m.set_protocol_version(version);
  m.set_node(node);
  pb::Hello* h = m.mutable_hello();
  h->set_protocol_version(version);
  h->set_node(node);
  for (const std::string& c : cameras) h->add_cameras(c);
  return m;
}

NodeLinkStatus StatusOf(const FusionLink& f, const std::string& node) {
  for (const NodeLinkStatus& s : f.status()) {
    if (s.name == node) return s;
  }
  FAIL("no node " << node);
  return {};
}

TEST_CASE("node link: frames with detections on the fusion clock, and a segmentation round") {
  const NodesConfig config = TwoNodes();
  FusionLink fusion(config, kCameras);
  NodesConfig at = config;
  at.endpoint = fusion.bound_endpoint();
  std::mutex mutex;
  std::vector<RemoteViewFrame> got;
  fusion.SetFrameHandler(0, [&](const RemoteViewFrame& f) {
    std::lock_guard<std::mutex> lock(mutex);
    got.push_back(f);
  });
  fusion.StartDelivery();
  // Node a answers requests with a label map (a block of label 3 in its ROI),
  // except those of round 1, which it leaves unanswered (then late).
  CaptureLink* a_link = nullptr;
  std::atomic<int> requests{0};
  SegmentationRequest seen;
  std::vector<std::pair<int, std::int64_t>> seen_views;
  std::uint64_t late_id = 0;
  CaptureLink::Handlers h;
  h.segment = [&](const SegmentationRequest& r,
                  const std::vector<std::pair<int, std::int64_t>>& views, std::uint64_t id) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      seen = r;
      seen_views = views;
    }
    ++requests;
    if (r.round == 1) {
      late_id = id;
      return;
    }
    for (const auto& [c, frame_id] : views) {
      ViewSegment s;
      s.has_image = true;
      s.labels = cv::Mat::zeros(120, 160, CV_8U);
      s.roi = cv::Rect(40, 30, 50, 60);
      s.labels(cv::Rect(50, 40, 20, 30)).setTo(3);
      s.quality.area = {100, 600};
      s.quality.prior_iou = 0.8;
      a_link->SendSegment(id, c, frame_id, s);
    }
  };
  CaptureLink a(at, config.capture[0], kCameras, h);
  a_link = &a;
  REQUIRE(WaitFor([&] { return a.accepted() && a.clock_synchronised(); }));
  CHECK(std::llabs(a.clock_offset_ns()) < 2'000'000);  // one host: ~0
  CHECK(fusion.Connected(0));
  CHECK_FALSE(fusion.Connected(2));  // node b never came

  FrameMetadata meta;
  meta.frame_id = 7;
  meta.device_timestamp_ns = 123;
  meta.host_timestamp_ns = MonotonicNowNs();
  ViewDetections d;
  d.uv[3] = {320.5, 100.25};
  d.confidence[3] = 0.9;
  d.uv[9] = {10, 20};
  d.confidence[9] = 0.4;
  a.SendFrame(0, meta, &d, 0, 640, 480, 42);
  REQUIRE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !got.empty();
  }));
  {
    std::lock_guard<std::mutex> lock(mutex);
    CHECK(got[0].meta.frame_id == 7);
    CHECK(got[0].meta.device_timestamp_ns == 123);
    CHECK(std::llabs(got[0].meta.host_timestamp_ns - meta.host_timestamp_ns) < 2'000'000);
    CHECK(got[0].session_frame == 42);
  }
  const std::optional<ViewDetections> kept = fusion.Detections(0, 7);
  REQUIRE(kept);
  CHECK(kept->uv[3] == Eigen::Vector2d(320.5, 100.25));
  CHECK(kept->confidence[9] == 0.4);
  CHECK(kept->confidence[0] == 0);
  CHECK_FALSE(fusion.Detections(0, 8));
  CHECK(fusion.Streaming(0, 1.0));
  CHECK_FALSE(fusion.Streaming(1, 1.0));

  SegmentationRequest r;
  r.epoch = 2;
  r.frame = 11;
  r.round = 0;
  r.sample_dofs = {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-1, 0.5, 7)};
  r.prior.samples = 2;
  r.prior.rotation_sigma_deg = 1.5;
  r.coarse_levels = 2;
  std::vector<ViewSegment> out;
  fusion.Segment(r, {7, -1, 9}, &out);  // view 2's node b is not connected
  REQUIRE(out.size() == 3);
  REQUIRE(out[0].has_image);
  CHECK(out[0].roi == cv::Rect(40, 30, 50, 60));
  CHECK(cv::countNonZero(out[0].labels == 3) == 20 * 30);
  CHECK(cv::countNonZero(out[0].labels) == 20 * 30);
  CHECK(out[0].quality.area == std::vector<double>{100, 600});
  CHECK(out[0].quality.prior_iou == 0.8);
  CHECK_FALSE(out[1].has_image);
  CHECK_FALSE(out[2].has_image);
  {
    std::lock_guard<std::mutex> lock(mutex);
    CHECK(seen.epoch == 2);
    CHECK(seen.coarse_levels == 2);
    CHECK(seen.prior.rotation_sigma_deg == 1.5);
    REQUIRE(seen.sample_dofs.size() == 2);
    CHECK(seen.sample_dofs[1] == Eigen::Vector3d(-1, 0.5, 7));
    CHECK(seen_views == std::vector<std::pair<int, std::int64_t>>{{0, 7}});
  }
  // Round 1 is not answered in time: the view is missing, counted; the
  // answer that comes after is late.
  r.round = 1;
  const auto t0 = std::chrono::steady_clock::now();
  fusion.Segment(r, {7, -1, -1}, &out);
  const double waited_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  CHECK_FALSE(out[0].has_image);
  CHECK(waited_ms >= 250);
  CHECK(StatusOf(fusion, "a").segments_missing == 1);
  ViewSegment s;
  a.SendSegment(late_id, 0, 7, s);
  CHECK(WaitFor([&] { return StatusOf(fusion, "a").segments_late == 1; }));
  CHECK(StatusOf(fusion, "a").segments == 1);
  CHECK(StatusOf(fusion, "a").frames == 1);
}

TEST_CASE("node link: bad nodes and bad messages are refused, named and counted") {
  const NodesConfig config = TwoNodes();
  FusionLink fusion(config, kCameras);
  const std::string endpoint = fusion.bound_endpoint();
  std::atomic<int> frames{0};
  for (int c = 0; c < 3; ++c) fusion.SetFrameHandler(c, [&](const RemoteViewFrame&) { ++frames; });
  fusion.StartDelivery();

  SECTION("another protocol version") {
    RawNode a("a", endpoint);
    a.Send(Hello("a", {"cam_0", "cam_1"}, 2));
    const std::optional<pb::HelloReply> r = a.HelloReply();
    REQUIRE(r);
    CHECK_FALSE(r->accepted());
    CHECK_THAT(r->reason(), Catch::Contains("version 2"));
    CHECK(StatusOf(fusion, "a").dropped == 1);
    CHECK_FALSE(fusion.Connected(0));
  }
  SECTION("a node the config does not list") {
    RawNode z("zed", endpoint);
    z.Send(Hello("zed", {"cam_0"}));
    const std::optional<pb::HelloReply> r = z.HelloReply();
    REQUIRE(r);
    CHECK_FALSE(r->accepted());
    CHECK_THAT(r->reason(), Catch::Contains("unknown capture node 'zed'"));
  }
  SECTION("a node that claims another node's camera") {
    RawNode b("b", endpoint);
    b.Send(Hello("b", {"cam_2", "cam_0"}));
    const std::optional<pb::HelloReply> r = b.HelloReply();
    REQUIRE(r);
    CHECK_FALSE(r->accepted());
    CHECK_THAT(r->reason(), Catch::Contains("'cam_0'") && Catch::Contains("node 'a'"));
    CHECK_FALSE(fusion.Connected(2));
  }
  SECTION("frames for unknown or foreign cameras, malformed bytes, a jumped clock") {
    RawNode a("a", endpoint);
    a.Send(Hello("a", {"cam_0", "cam_1"}));
    const std::optional<pb::HelloReply> r = a.HelloReply();
    REQUIRE(r);
    REQUIRE(r->accepted());
    auto frame = [&](const std::string& camera, TimestampNs host_ns, std::int64_t id) {
      pb::NodeMessage m;
      m.set_protocol_version(kNodeProtocolVersion);
      m.set_node("a");
      pb::ViewFrame* f = m.mutable_view_frame();
      f->set_camera(camera);
      f->set_frame_id(id);
      f->set_host_timestamp_ns(host_ns);
      f->set_clock_synchronised(true);
      return m;
    };
    a.Send(frame("cam_9", MonotonicNowNs(), 1));                // unknown
    a.Send(frame("cam_2", MonotonicNowNs(), 2));                // node b's
    a.Send(frame("cam_0", MonotonicNowNs() + 800'000'000, 3));  // 800 ms ahead
    a.SendBytes(std::string("\x0a\xff\xff\xff garbage", 12));   // malformed
    pb::NodeMessage bad = frame("cam_0", MonotonicNowNs(), 4);  // a bad joint
    pb::Joint2D* j = bad.mutable_view_frame()->add_detections();
    j->set_joint(40);
    j->set_confidence(0.5);
    bad.mutable_view_frame()->set_detected(true);
    a.Send(bad);
    pb::NodeMessage good = frame("cam_0", MonotonicNowNs(), 5);  // the good one
    pb::Joint2D* k = good.mutable_view_frame()->add_detections();
    k->set_joint(3);
    k->set_u(10);
    k->set_v(11);
    k->set_confidence(0.5);
    good.mutable_view_frame()->set_detected(true);
    a.Send(good);
    REQUIRE(WaitFor([&] { return frames.load() == 1; }));
    CHECK(WaitFor([&] { return StatusOf(fusion, "a").dropped == 5; }));
    CHECK(StatusOf(fusion, "a").frames == 1);
    REQUIRE(fusion.Detections(0, 5));
    CHECK(fusion.Detections(0, 5)->confidence[3] == 0.5);
    CHECK_FALSE(fusion.Detections(0, 3));
    CHECK_FALSE(fusion.Detections(0, 4));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    CHECK(frames.load() == 1);
  }
}

TEST_CASE("node link: a node that goes silent is lost, and accepted again when it comes back") {
  NodesConfig config = TwoNodes();
  config.node_timeout_s = 0.4;
  FusionLink fusion(config, kCameras);
  NodesConfig at = config;
  at.endpoint = fusion.bound_endpoint();
  {
    CaptureLink b(at, config.capture[1], kCameras, {});
    REQUIRE(WaitFor([&] { return fusion.Connected(2); }));
  }  // gone
  REQUIRE(WaitFor([&] { return !fusion.Connected(2); }, 3.0));
  CaptureLink b(at, config.capture[1], kCameras, {});
  REQUIRE(WaitFor([&] { return fusion.Connected(2) && b.accepted(); }, 3.0));
  CHECK(StatusOf(fusion, "b").rejoins == 1);
}

TEST_CASE("node link: a capture node whose clock jumps estimates its offset again") {
  const NodesConfig config = TwoNodes();
  FusionLink fusion(config, kCameras);
  NodesConfig at = config;
  at.endpoint = fusion.bound_endpoint();
  std::atomic<TimestampNs> jump{0};
  CaptureLink a(at, config.capture[0], kCameras, {},
                [&] { return MonotonicNowNs() + jump.load(); });
  REQUIRE(WaitFor([&] { return a.accepted() && a.clock_synchronised(); }));
  CHECK(std::llabs(a.clock_offset_ns()) < 2'000'000);
  jump = 3'000'000'000;  // the node's clock steps 3 s ahead
  CHECK(WaitFor([&] { return std::llabs(a.clock_offset_ns() + 3'000'000'000) < 2'000'000; }));
}

TEST_CASE(
    "node link: CURVE: a node with the fusion node's public key is accepted, one with "
    "another key is not") {
  const CurveKeyPair server = GenerateCurveKeyPair(), other = GenerateCurveKeyPair();
  NodesConfig config = TwoNodes();
  config.curve_secret_key = server.secret_key;
  FusionLink fusion(config, kCameras);
  NodesConfig at = config;
  at.endpoint = fusion.bound_endpoint();
  at.curve_secret_key.clear();
  at.curve_public_key = other.public_key;
  {
    CaptureLink wrong(at, config.capture[1], kCameras, {});
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    CHECK_FALSE(wrong.accepted());
    CHECK_FALSE(fusion.Connected(2));
  }
  at.curve_public_key = server.public_key;
  CaptureLink right(at, config.capture[1], kCameras, {});
  CHECK(WaitFor([&] { return right.accepted() && fusion.Connected(2); }));
  // Off loopback without keys: refused before anything is sent.
  NodesConfig open = TwoNodes();
  open.endpoint = "tcp://0.0.0.0:*";
  CHECK_THROWS_WITH(FusionLink(open, kCameras), Catch::Contains("CURVE"));
}

}  // namespace
}  // namespace stagecap
