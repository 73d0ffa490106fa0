#include "pipeline/service_config.h"

#include <filesystem>
#include <iostream>

#include <catch2/catch.hpp>

#include "support/shared_data.h"

namespace stagecap {
namespace {

namespace fs = std::filesystem;

TEST_CASE("service config: a replay expands to the session's cameras", "[config]") {
  const fs::path dir = testing::BinaryDir() / "test_fixtures/sim_switch";
  if (!fs::exists(dir / "session.yaml")) {
    std::cout << "SKIPPED: the simulator fixture session is absent (run through ctest)\n";
    return;
  }
  const ServiceConfig c = ParseServiceConfig(
      "studio: {name: t}\n"
      "replay: {session: sim_switch, pacing: consumer}\n"
      "pipeline: {method: bt_det, detections: session, when_behind: wait, max_in_flight: 3, drop_after_ms: 50}\n"
      "publish: {endpoint: 'tcp://127.0.0.1:6000', topic: alice}\n"
      "control: {endpoint: ''}\n",
      "mem.yaml", dir.parent_path());
  REQUIRE(c.studio.cameras.size() == 3);
  CHECK(c.studio.cameras[0].backend == "replay");
  CHECK(c.studio.cameras[0].replay.pacing == ReplayPacing::kConsumer);
  CHECK(c.studio.cameras[0].stream.width == 320);
  CHECK(c.studio.group.sync.fps == 30);
  REQUIRE(c.actor.has_value());
  CHECK(c.actor->filename() == "actor.yaml");
  CHECK(c.pipeline.tracker.method == TrackingMethod::kBtDet);
  CHECK(c.pipeline.when_behind == WhenBehind::kWait);
  CHECK(c.pipeline.max_in_flight == 3);
  CHECK(c.pipeline.drop_after_ms == 50);
  CHECK(c.topic == "alice");
  CHECK(c.control.endpoint.empty());
  // Paced at the recorded rate, the live policy holds; consumer-paced, a
  // replay never drops (it would discard frames as fast as they decode).
  const std::string paced =
      "studio: {name: t}\n"
      "replay: {session: sim_switch, pacing: PACING}\n"
      "pipeline: {method: full, when_behind: drop}\n";
  auto with = [&](const std::string& pacing) {
    std::string y = paced;
    y.replace(y.find("PACING"), 6, pacing);
    return ParseServiceConfig(y, "mem.yaml", dir.parent_path());
  };
  CHECK(with("recorded").pipeline.when_behind == WhenBehind::kDrop);
  CHECK(with("consumer").pipeline.when_behind == WhenBehind::kWait);
}

TEST_CASE("service config: bad input is an error naming the file and key", "[config]") {
  const std::string cams = "cameras:\n  - {name: cam_01, backend: aravis, id: Fake_1}\n";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {cams + "pipeline: {methd: full}\n", "pipeline.methd"},
      {cams + "pipeline: {method: magic}\n", "unknown method 'magic'"},
      {cams + "pipeline: {detections: psychic}\n", "unknown detections"},
      {cams + "pipeline: {drop_after_ms: -1}\n", "drop_after_ms"},
      {cams + "pipeline: {max_in_flight: 0}\n", "max_in_flight"},
      {cams + "pipeline: {when_behind: panic}\n", "when_behind"},
      {cams + "publish: {endpoint: 'tcp://0.0.0.0:5555'}\n", "curve_secret_key"},
      {cams + "publish: {curve_secret_key: short}\n", "40 characters"},
      {cams + "control: {endpoint: 'tcp://10.0.0.1:5556'}\n", "loopback"},
      {cams + "status_interval_s: 0\n", "status_interval_s"},
      {cams + "replay: {session: /nonexistent/session}\n", "either `replay` or `cameras`"},
      {"replay: {session: /nonexistent/session}\n", "/nonexistent/session"},
      {"studio: {name: x}\n", "cameras"},
      {cams + "publish: {vmc: {port: 0}}\n", "publish.vmc.port"},
      {cams + "publish: {vmc: {host: ''}}\n", "publish.vmc.host"},
      {cams + "publish: {vmc: {rate_hz: -1}}\n", "publish.vmc.rate_hz"},
      {cams + "publish: {vmc: {prot: 39539}}\n", "publish.vmc.prot"},
      {cams + "smoothing: {arms: {accel_sigma: -1}}\n", "smoothing.arms"},
      {cams + "smoothing: {lag_frames: 3}\n", "lag_frames"},
      {cams + "smoothing: {fingers: {accel_sigma: 1}}\n", "smoothing.fingers"},
  };
  for (const auto& [yaml, why] : bad) {
    INFO(yaml);
    try {
      ParseServiceConfig(yaml, "daemon.yaml", "/tmp");
      FAIL("accepted");
    } catch (const std::exception& e) {
      CHECK_THAT(e.what(), Catch::Contains(why));
      CHECK_THAT(e.what(), Catch::Contains("daemon.yaml"));
    }
  }
}

TEST_CASE("service config: VMC output and smoothing", "[config]") {
  const std::string cams = "cameras:\n  - {name: cam_01, backend: aravis, id: Fake_1}\n";
  const ServiceConfig plain = ParseServiceConfig(cams, "daemon.yaml", "/tmp");
  CHECK_FALSE(plain.vmc);
  CHECK(plain.smoothing_enabled);  // on by default in the service
  CHECK(plain.smoothing.lag_frames == 1);
  const ServiceConfig c = ParseServiceConfig(
      cams +
          "publish: {vmc: {host: studio-pc, port: 39540, rate_hz: 60}}\n"
          "smoothing: {enabled: false, lag_frames: 0, hands: {accel_sigma: 30}}\n",
      "daemon.yaml", "/tmp");
  REQUIRE(c.vmc);
  CHECK(c.vmc->host == "studio-pc");
  CHECK(c.vmc->port == 39540);
  CHECK(c.vmc->rate_hz == 60);
  CHECK_FALSE(c.smoothing_enabled);
  CHECK(c.smoothing.lag_frames == 0);
  CHECK(c.smoothing.group(PoseFilterGroup::kHands).accel_sigma == 30);
  CHECK(c.smoothing.group(PoseFilterGroup::kHands).measurement_sigma ==
        PoseFilterOptions{}.group(PoseFilterGroup::kHands).measurement_sigma);
  const ServiceConfig defaults =
      ParseServiceConfig(cams + "publish: {vmc: {}}\n", "daemon.yaml", "/tmp");
  REQUIRE(defaults.vmc);
  CHECK(defaults.vmc->port == kVmcDefaultPort);
}

TEST_CASE("service config: capture nodes and a fusion node, and what is wrong with them",
          "[config]") {
  const std::string cams =
      "cameras:\n"
      "  - {name: cam_01, backend: aravis, id: Fake_1}\n"
      "  - {name: cam_02, backend: aravis, id: Fake_2}\n"
      "  - {name: cam_03, backend: aravis, id: Fake_3}\n";
  const std::string nodes =
      "nodes:\n"
      "  fusion: {endpoint: 'tcp://127.0.0.1:7000', segment_timeout_ms: 80}\n"
      "  capture:\n"
      "    - {name: left, cameras: [cam_01, cam_02], frame_buffer: 4}\n"
      "    - {name: right, cameras: [cam_03]}\n";
  ServiceConfig c =
      ParseServiceConfig(cams + nodes + "role: capture\nnode: right\n", "mem.yaml", ".");
  CHECK(c.role == NodeRole::kCapture);
  CHECK(c.node == "right");
  REQUIRE(c.nodes);
  CHECK(c.nodes->endpoint == "tcp://127.0.0.1:7000");
  CHECK(c.nodes->segment_timeout_ms == 80);
  CHECK(c.nodes->capture[0].frame_buffer == 4);
  CHECK(c.nodes->capture[1].frame_buffer == 8);
  REQUIRE(c.nodes->OwnerOf("cam_02"));
  CHECK(c.nodes->OwnerOf("cam_02")->name == "left");
  CHECK_FALSE(c.nodes->OwnerOf("cam_09"));
  // --role / --node override the file.
  SetNodeRole(c, "fusion", "", "mem.yaml");
  CHECK(c.role == NodeRole::kFusion);
  CHECK_THROWS_WITH(SetNodeRole(c, "capture", "middle", "mem.yaml"),
                    Catch::Contains("no capture node 'middle'"));
  CHECK_THROWS_WITH(SetNodeRole(c, "boss", "", "mem.yaml"), Catch::Contains("unknown role 'boss'"));
  // Without nodes: only the single role.
  ServiceConfig single = ParseServiceConfig(cams, "mem.yaml", ".");
  CHECK(single.role == NodeRole::kSingle);
  CHECK_THROWS_WITH(SetNodeRole(single, "fusion", "", "mem.yaml"),
                    Catch::Contains("role fusion needs a `nodes` section"));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01, cam_09]}\n",
       "unknown camera 'cam_09'"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01]}\n"
              "    - {name: b, cameras: [cam_01]}\n",
       "camera 'cam_01' is already on node 'a'"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01]}\n"
              "    - {name: a, cameras: [cam_02]}\n",
       "a second capture node 'a'"},
      {cams + "nodes:\n  capture:\n    - {name: fusion, cameras: [cam_01]}\n",
       "'fusion' cannot name a capture node"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01], frame_buffer: 1}\n",
       "frame_buffer"},
      {cams + "nodes:\n  capture:\n    - {name: a, camera: [cam_01]}\n", "nodes.capture"},
      {cams + "nodes:\n  fusion: {endpoint: 'tcp://0.0.0.0:7000'}\n"
              "  capture:\n    - {name: a, cameras: [cam_01, cam_02, cam_03]}\n",
       "requires CURVE"},
      {cams + "nodes:\n  fusion: {segment_timeout_ms: 0}\n  capture:\n    - {name: a, cameras: "
              "[cam_01, cam_02, cam_03]}\n",
       "segment_timeout_ms"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01, cam_02]}\nrole: fusion\n",
       "camera 'cam_03' is on no capture node"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01, cam_02, cam_03]}\n"
              "pipeline: {method: bt}\nrole: fusion\n",
       "role fusion runs the full method only"},
      {cams + "nodes:\n  capture:\n    - {name: a, cameras: [cam_01, cam_02, cam_03]}\n"
              "role: capture\n",
       "role capture needs the node's name"},
  };
  for (const auto& [yaml, expected] : bad) {
    INFO(yaml);
    CHECK_THROWS_WITH(ParseServiceConfig(yaml, "mem.yaml", "."),
                      Catch::Contains("mem.yaml") && Catch::Contains(expected));
  }
}

}  // namespace
}  // namespace stagecap
