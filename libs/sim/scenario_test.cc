#include "sim/scenario.h"

#include <iostream>

#include <catch2/catch.hpp>

#include "core/yaml_map.h"

namespace stagecap {
namespace {

const char* kMinimal = R"(stagecap_scenario: 1
name: t
frames: 10
motion: {bvh: /usr/share/assimp/models/BVH/01_01.bvh}
)";

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseScenario(yaml, "t.yaml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST_CASE("built-in scenarios parse") {
  const auto names = BuiltinScenarioNames();
  CHECK(names == std::vector<std::string>{"dark_spots", "detector_dropout", "fast_turns", "harsh",
                                          "stage_lights", "studio_constant"});
  if (!std::filesystem::exists("/usr/share/assimp/models/BVH/01_01.bvh")) {
    std::cout
        << "SKIPPED: Debian's assimp-testmodels is not installed (scripts/setup.sh installs it)\n";
    return;
  }
  for (const auto& n : names) {
    const Scenario s = LoadScenario(n);
    CHECK(s.name == n);
    CHECK(s.frames == 300);
    CHECK(s.cameras.count == (n == "fast_turns" ? 6 : 4));
    CHECK(s.cameras.width == 640);
    CHECK(s.cameras.fps == 30);
  }
  CHECK(LoadScenario("harsh").lighting.keyframes.size() == 4);
  // The fast ones: another clip, and a clip played at twice its speed.
  CHECK(LoadScenario("dark_spots").motion.bvh == "/usr/share/assimp/models/BVH/Boxing_Toes.bvh");
  CHECK(LoadScenario("fast_turns").motion.speed == 2.0);
  const Scenario d = LoadScenario("detector_dropout");
  REQUIRE(d.detections.dropouts.size() == 4);
  CHECK(d.detections.dropouts[0].cameras == std::vector<int>{0, 1, 2});
  CHECK(d.detections.dropouts[0].joints.size() == 4);
}

TEST_CASE("unknown keys and bad values name their path") {
  if (!std::filesystem::exists("/usr/share/assimp/models/BVH/01_01.bvh")) {
    std::cout << "SKIPPED: Debian's assimp-testmodels is not installed\n";
    return;
  }
  CHECK(ErrorOf(kMinimal) == "no error");
  CHECK_THAT(ErrorOf(std::string(kMinimal) + "cameras: {ring: {radus_m: 3}}\n"),
             Catch::Contains("t.yaml:5") && Catch::Contains("cameras.ring.radus_m: unknown key"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) + "lightning: {}\n"),
             Catch::Contains("lightning: unknown key"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) + "lighting: {lights: [{type: laser}]}\n"),
             Catch::Contains("lighting.lights[0].type") && Catch::Contains("laser"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) + "cameras: {width: many}\n"),
             Catch::Contains("cameras.width") && Catch::Contains("integer"));
  CHECK_THAT(ErrorOf("stagecap_scenario: 1\nmotion: {bvh: /nonexistent/clip.bvh}\n"),
             Catch::Contains("motion.bvh") && Catch::Contains("/nonexistent/clip.bvh"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) +
                     "room: {walls: {pattern: image, image: /nonexistent/wall.png}}\n"),
             Catch::Contains("room.walls.image") && Catch::Contains("/nonexistent/wall.png"));
  CHECK_THAT(ErrorOf("motion: {bvh: x}\n"), Catch::Contains("stagecap_scenario: missing"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) +
                     "detections: {dropouts: [{cameras: [7], from_s: 0, to_s: 1}]}\n"),
             Catch::Contains("detections.dropouts[0].cameras") && Catch::Contains("no camera 7"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) +
                     "detections: {dropouts: [{joints: [l_wirst], from_s: 0, to_s: 1}]}\n"),
             Catch::Contains("unknown joint 'l_wirst'"));
  CHECK_THAT(ErrorOf(std::string(kMinimal) + "detections: {dropouts: [{from_s: 2, to_s: 1}]}\n"),
             Catch::Contains("to_s") && Catch::Contains("after from_s"));
  CHECK_THROWS_WITH(LoadScenario("nonexistent_scenario"),
                    Catch::Contains("nonexistent_scenario") && Catch::Contains("stage_lights"));
}

TEST_CASE("lighting timeline: fades, switches, flicker") {
  if (!std::filesystem::exists("/usr/share/assimp/models/BVH/01_01.bvh")) {
    std::cout << "SKIPPED: Debian's assimp-testmodels is not installed\n";
    return;
  }
  const Scenario s = ParseScenario(std::string(kMinimal) + R"(lighting:
  ambient: [0.1, 0.1, 0.1]
  lights:
    - {type: directional, intensity: 1.0, color: [1, 0, 0]}
    - {type: point, intensity: 0.0, position: [0, 0, 3]}
  keyframes:
    - {t: 0, lights: [{color: [1, 0, 0]}]}
    - {t: 2, lights: [{color: [0, 0, 1]}]}
    - {t: 4, switch: true, ambient: [0.5, 0.5, 0.5], lights: [{}, {intensity: 2.0}]}
  flicker: {frequency_hz: 1, depth: 0.5, light: 0}
)",
                                   "t.yaml");
  const ScenarioLighting& l = s.lighting;
  // Halfway through the fade the colour is the mean; flicker at t = 1 s (sin = 0) halves... 0.75x.
  const Lighting mid = l.At(1.0);
  CHECK((mid.lights[0].color_rgb - Eigen::Vector3d(0.5, 0, 0.5)).norm() < 1e-9);
  CHECK(mid.lights[0].intensity == Approx(1.0 - 0.5 * 0.5));
  // Before the switch: the old state; after it: the new one.
  CHECK(l.At(3.99).ambient_rgb.x() == Approx(0.1));
  CHECK(l.At(3.99).lights[1].intensity == Approx(0.0));
  CHECK(l.At(4.0).ambient_rgb.x() == Approx(0.5));
  CHECK(l.At(4.01).lights[1].intensity == Approx(2.0));
  CHECK((l.At(10).lights[0].color_rgb - Eigen::Vector3d(0, 0, 1)).norm() < 1e-9);
}

}  // namespace
}  // namespace stagecap
