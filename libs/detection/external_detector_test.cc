#include "detection/external_detector.h"

#include <catch2/catch.hpp>
#include <zmq.hpp>

#include "core/options.h"

using namespace stagecap;

TEST_CASE("external detections arrive over ZeroMQ and are matched to camera and frame") {
  ExternalDetectorOptions options;
  options.endpoint = "tcp://127.0.0.1:*";
  options.timeout_ms = 500;
  options.camera_names = {"cam_01", "cam_02"};
  ExternalDetector detector(options);

  zmq::context_t context;
  zmq::socket_t push(context, zmq::socket_type::push);
  push.set(zmq::sockopt::linger, 0);
  push.connect(detector.bound_endpoint());
  auto send = [&](const std::string& s) { push.send(zmq::buffer(s), zmq::send_flags::none); };
  // Out of order, by name and index, one malformed, one stale.
  send(R"({"camera": "cam_02", "frame": 3, "joints": {"neck": [50, 60, 0.8]}})");
  send(R"({"camera": 0, "frame": 3, "timestamp_ns": 100, "joints": {"l_wrist": [1, 2, 0.5]}})");
  send(R"({"camera": 7, "frame": 3, "joints": {"neck": [)");
  send(R"({"camera": 0, "frame": 2, "joints": {"neck": [9, 9, 0.9]}})");

  auto a = detector.Detect({0, 3, {}, {}});
  REQUIRE(a.person_found);
  CHECK(a.joints[static_cast<int>(CanonicalJoint::kLWrist)].uv_px.y() == 2);
  auto b = detector.Detect({1, 3, {}, {}});
  REQUIRE(b.person_found);
  CHECK(b.joints[static_cast<int>(CanonicalJoint::kNeck)].uv_px.x() == 50);
  // Frame 2 of camera 0 is older than the request already served: dropped.
  CHECK_FALSE(detector.Detect({0, 2, {}, {}}).person_found);
  CHECK(detector.malformed_messages() == 1);
  // Nothing for frame 4 within the timeout: no detection, no exception.
  CHECK_FALSE(detector.Detect({0, 4, {}, {}}).person_found);
}

TEST_CASE("a full buffer gives up the messages furthest ahead, not the ones due next") {
  ExternalDetectorOptions options;
  options.endpoint = "tcp://127.0.0.1:*";
  options.timeout_ms = 300;
  options.max_pending = 3;
  ExternalDetector detector(options);
  zmq::context_t context;
  zmq::socket_t push(context, zmq::socket_type::push);
  push.set(zmq::sockopt::linger, 0);
  push.connect(detector.bound_endpoint());
  // Camera 0 runs ahead (frames 1..5) before camera 1 sends frame 0.
  for (int f = 1; f <= 5; ++f) {
    const std::string m =
        R"({"camera": 0, "frame": )" + std::to_string(f) + R"(, "joints": {"neck": [1, 1, 1]}})";
    push.send(zmq::buffer(m), zmq::send_flags::none);
  }
  push.send(zmq::buffer(std::string(R"({"camera": 1, "frame": 0, "joints": {"neck": [2, 2, 1]}})")),
            zmq::send_flags::none);
  CHECK(detector.Detect({1, 0, {}, {}}).person_found);
  CHECK(detector.Detect({0, 1, {}, {}}).person_found);
  CHECK(detector.Detect({0, 2, {}, {}}).person_found);
  CHECK_FALSE(detector.Detect({0, 5, {}, {}}).person_found);  // given up when full
}

TEST_CASE("external detection messages are validated field by field") {
  const std::vector<std::string> names = {"cam_01"};
  CHECK(ParseExternalDetection(R"({"camera": "cam_01", "frame": 5, "joints": {}})", names)
            .second.frame == 5);
  CHECK_THROWS_WITH(ParseExternalDetection(R"({"frame": 5, "joints": {}})", names),
                    Catch::Contains("camera"));
  CHECK_THROWS_WITH(ParseExternalDetection(R"({"camera": "x", "frame": 5, "joints": {}})", names),
                    Catch::Contains("unknown"));
  CHECK_THROWS(ParseExternalDetection("[1, 2]", names));
  // An index past the cameras (found by fuzzing: it was queued for a view
  // that never asks for it, taking a slot of the pending buffer).
  CHECK_THROWS_WITH(ParseExternalDetection(R"({"camera": 1, "frame": 5, "joints": {}})", names),
                    Catch::Contains("out of range"));
  CHECK_THROWS_WITH(
      ParseExternalDetection(R"({"camera": 99999999999, "frame": 5, "joints": {}})", names),
      Catch::Contains("out of range"));
  CHECK_THROWS_WITH(ParseExternalDetection(R"({"camera": -1, "frame": 5, "joints": {}})", names),
                    Catch::Contains("negative"));
}

TEST_CASE("an endpoint that cannot be bound is a start-up error") {
  ExternalDetectorOptions options;
  options.endpoint = "nonsense://endpoint";
  CHECK_THROWS_AS(ExternalDetector(options), DetectorError);
  options.endpoint.clear();
  CHECK_THROWS_AS(ExternalDetector(options), OptionsError);
}
