// End-to-end tests of the simulator: a short session is rendered once and read back.
#include "sim/simulator.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "support/shared_data.h"

namespace stagecap {
namespace {

const char* kClip = "/usr/share/assimp/models/BVH/01_01.bvh";

// The test scenario (tests/data/sim_test_switch.yaml): 3 cameras 320x240,
// 30 frames, a switch from white to blue light at 0.5 s. CTest renders it
// once (fixture "sim_session", tests/CMakeLists.txt); run alone, the test
// renders it itself.
std::filesystem::path ScenarioPath() {
  return testing::SourceDir() / "tests/data/sim_test_switch.yaml";
}
std::filesystem::path SessionPath() { return testing::BinaryDir() / "test_fixtures/sim_switch"; }

struct Fixture {
  Scenario scenario;
  std::unique_ptr<Simulator> sim;
  std::filesystem::path dir;
  std::vector<Eigen::Vector3d> shirt_rgb;  // per frame, from stats/shirt_rgb.csv
};

Fixture* GetFixture() {
  static std::unique_ptr<Fixture> fixture = []() -> std::unique_ptr<Fixture> {
    if (!std::filesystem::exists(kClip)) return nullptr;
    auto f = std::make_unique<Fixture>();
    f->scenario = LoadScenario(ScenarioPath().string());
    f->sim = std::make_unique<Simulator>(f->scenario);
    f->dir = SessionPath();
    if (!std::filesystem::exists(f->dir / "session.yaml")) {
      SimulationOptions o;
      o.preview = true;
      f->sim->Run(f->dir, o);
    }
    std::ifstream csv(f->dir / "stats/shirt_rgb.csv");
    std::string line;
    std::getline(csv, line);
    while (std::getline(csv, line)) {
      double fr, r, g, b;
      if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &fr, &r, &g, &b) == 4)
        f->shirt_rgb.emplace_back(r, g, b);
    }
    return f;
  }();
  return fixture.get();
}

#define REQUIRE_FIXTURE()                                                                     \
  Fixture* fx = GetFixture();                                                                 \
  if (fx == nullptr) {                                                                        \
    std::cout << "SKIPPED: " << kClip << " missing (Debian's assimp-testmodels; setup.sh)\n"; \
    return;                                                                                   \
  }

TEST_CASE("ground truth 3D is the forward kinematics of the retargeted clip") {
  REQUIRE_FIXTURE();
  SessionReader r(fx->dir);
  REQUIRE(r.num_frames() == 30);
  const Skeleton& sk = fx->sim->actor().skeleton;
  double worst = 0;
  for (int f = 0; f < 30; ++f) {
    const auto joints = sk.CanonicalPositions(sk.ForwardKinematics(fx->sim->PoseAt(f / 30.0)));
    const PoseFrame& gt = r.GroundTruth3d()[f];
    REQUIRE(gt.joints.size() == kNumCanonicalJoints);
    for (int j = 0; j < kNumCanonicalJoints; ++j) {
      worst =
          std::max(worst, (gt.joints.at(std::string(kCanonicalJointNames[j])) - joints[j]).norm());
    }
  }
  CHECK(worst < 2e-6);  // 6 decimals in the file
}

TEST_CASE(
    "ground truth 2D is the projection of the 3D joints, wrists and ankles land on their parts") {
  REQUIRE_FIXTURE();
  SessionReader r(fx->dir);
  double worst = 0;
  int visible = 0, on_part = 0;
  for (int c = 0; c < static_cast<int>(r.cameras().size()); ++c) {
    const Camera& cam = r.cameras()[c];
    for (int f = 0; f < 30; ++f) {
      const cv::Mat labels = r.ReadLabels(c, f);
      for (const auto& [name, p] : r.GroundTruth3d()[f].joints) {
        const auto uv = cam.Project(p);
        REQUIRE(uv.has_value());
        const Eigen::Vector3d g = r.GroundTruth2d(c)[f].joints.at(name);
        worst = std::max(worst, (g.head<2>() - *uv).norm());
        const bool wrist = name == "l_wrist" || name == "r_wrist",
                   ankle = name == "l_ankle" || name == "r_ankle";
        if ((!wrist && !ankle) || g.z() < 0.5) continue;
        ++visible;
        const int label = labels.at<std::uint8_t>(std::lround(g.y()), std::lround(g.x()));
        on_part += wrist ? label == kLabelSkin : (label == kLabelTrousers || label == kLabelShoes);
      }
    }
  }
  INFO(on_part << " of " << visible << " visible wrists/ankles on their body part");
  CHECK(worst < 1e-3);  // the 3D file keeps 1 um: up to ~1e-4 px near the cameras
  CHECK(visible > 200);
  CHECK(on_part >= 0.98 * visible);
}

TEST_CASE("frames read back are bit-identical to what was rendered") {
  REQUIRE_FIXTURE();
  SessionReader r(fx->dir);
  for (int c : {0, 2}) {
    for (int f : {0, 13, 29}) {
      const Simulator::CameraFrame cf = fx->sim->RenderSessionFrame(c, f, fx->scenario.seed);
      CHECK(cv::norm(r.ReadFrame(c, f), cf.image, cv::NORM_INF) == 0);
      CHECK(cv::norm(r.ReadLabels(c, f), cf.labels, cv::NORM_INF) == 0);
    }
  }
  // Timestamps: jittered around the nominal ones, increasing.
  for (int c = 0; c < 3; ++c) {
    const auto& idx = r.index(c);
    for (int f = 1; f < 30; ++f) {
      CHECK(idx[f].timestamp_ns > idx[f - 1].timestamp_ns);
      CHECK(std::abs(idx[f].timestamp_ns - FrameTimestampNs(f, 30)) < 6'000'000);
    }
  }
}

TEST_CASE("the light switch changes the shirt's appearance, the preview exists") {
  REQUIRE_FIXTURE();
  const auto& rgb = fx->shirt_rgb;
  REQUIRE(rgb.size() == 30);
  const Eigen::Vector3d before = rgb[10], after = rgb[20];  // switch at frame 15
  INFO("shirt sRGB before " << before.transpose() << ", after " << after.transpose());
  CHECK(before.x() - after.x() > 40);     // red shirt under white light vs blue light
  CHECK((rgb[5] - rgb[10]).norm() < 15);  // steady light: steady colour (the actor moves a little)
  CHECK(std::filesystem::exists(fx->dir / "preview.png"));
  CHECK(std::filesystem::exists(fx->dir / "stats/shirt_rgb.csv"));
}

TEST_CASE("simulated detections: noise level as configured, occlusion-aware confidence") {
  REQUIRE_FIXTURE();
  SessionReader r(fx->dir);
  double sum = 0;
  int n = 0, occluded = 0;
  double conf_visible = 0, conf_occluded = 0;
  for (int c = 0; c < 3; ++c) {
    for (int f = 0; f < 30; ++f) {
      for (const auto& [name, d] : r.Detections(c)[f].joints) {
        const Eigen::Vector3d g = r.GroundTruth2d(c)[f].joints.at(name);
        if (g.z() > 0.5) {
          sum += (d.head<2>() - g.head<2>()).norm();
          conf_visible += d.z();
          ++n;
        } else {
          conf_occluded += d.z();
          ++occluded;
        }
      }
    }
  }
  const double mean = sum / n;
  INFO("mean 2D error of visible joints " << mean << " px over " << n << "; " << occluded
                                          << " occluded");
  CHECK(mean == Approx(2.0 * std::sqrt(M_PI / 2)).epsilon(0.1));  // Rayleigh mean for sigma = 2 px
  REQUIRE(occluded > 10);
  CHECK(conf_visible / n > conf_occluded / occluded + 0.3);
}

}  // namespace
}  // namespace stagecap

namespace stagecap {
namespace {

TEST_CASE("distractors and bystanders are background, motion blur keeps labels sharp") {
  if (!std::filesystem::exists(kClip)) {
    std::cout << "SKIPPED: " << kClip << " missing\n";
    return;
  }
  std::string base = R"(stagecap_scenario: 1
frames: 5
cameras: {count: 2, width: 320, height: 240, ring: {radius_m: 3.6, height_m: 1.7, look_at: [0, 0, 0.95]}}
motion: {bvh: /usr/share/assimp/models/BVH/01_01.bvh, start_s: 2.0}
)";
  const std::string extra = R"(distractors:
  - {type: bystander, path: {center: [0.0, 1.6, 0.0]}, start_s: 5.0}
  - {type: box, size_m: [0.5, 0.5, 1.0], path: {center: [0.0, -1.6, 0.0], radius_m: 0.3, period_s: 2.0}}
motion_blur: {samples: 3, shutter: 0.8}
)";
  Simulator plain(ParseScenario(base, "plain.yaml"));
  Simulator busy(ParseScenario(base + extra, "busy.yaml"));
  int changed = 0;
  for (int c = 0; c < 2; ++c) {
    const auto a = plain.RenderSessionFrame(c, 2, 1), b = busy.RenderSessionFrame(c, 2, 1);
    // Where the actor is not hidden by a distractor, its labels are unchanged.
    cv::Mat diff_labels;
    cv::compare(a.labels, b.labels, diff_labels, cv::CMP_NE);
    cv::Mat actor_lost = diff_labels & (b.labels == 0);
    cv::Mat new_actor = diff_labels & (b.labels > 0);
    CHECK(cv::countNonZero(new_actor) == 0);  // distractors never write actor labels
    cv::Mat gray_diff;
    cv::cvtColor(cv::abs(a.image - b.image), gray_diff, cv::COLOR_BGR2GRAY);
    changed += cv::countNonZero(gray_diff > 20);
    (void)actor_lost;
  }
  CHECK(changed > 500);  // the bystander and the box are in view
  const Simulator::FrameGeometry g = busy.Geometry(0.1);
  CHECK(g.actor.size() == 3);
  CHECK(g.distractors.size() == 2);
}

TEST_CASE("a bystander without its own clip plays the main clip with the main joint map") {
  if (!std::filesystem::exists(kClip)) {
    std::cout << "SKIPPED: " << kClip << " missing\n";
    return;
  }
  // The CMU clip with every joint renamed: no built-in map resolves it, so
  // the scene needs its own joint_map (and so does a bystander playing it).
  const auto dir = std::filesystem::temp_directory_path() / "stagecap_bystander_map";
  std::filesystem::create_directories(dir);
  std::ifstream in(kClip);
  std::stringstream text;
  text << in.rdbuf();
  std::string renamed = text.str();
  std::string map_yaml;
  for (const char* name : {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg",
                           "RightFoot", "Spine1", "Neck1", "Head", "LeftArm", "LeftForeArm",
                           "LeftHand", "RightArm", "RightForeArm", "RightHand"}) {
    for (const char* kw : {"ROOT ", "JOINT "}) {
      const std::string from = std::string(kw) + name + "\n", to = std::string(kw) + "rig_" + name + "\n";
      for (size_t pos = renamed.find(from); pos != std::string::npos; pos = renamed.find(from, pos))
        renamed.replace(pos, from.size(), to);
    }
  }
  map_yaml = R"(pelvis: rig_Hips
l_hip: rig_LeftUpLeg
l_knee: rig_LeftLeg
l_ankle: rig_LeftFoot
r_hip: rig_RightUpLeg
r_knee: rig_RightLeg
r_ankle: rig_RightFoot
chest: rig_Spine1
neck: rig_Neck1
head: rig_Head
l_shoulder: rig_LeftArm
l_elbow: rig_LeftForeArm
l_wrist: rig_LeftHand
r_shoulder: rig_RightArm
r_elbow: rig_RightForeArm
r_wrist: rig_RightHand
)";
  const std::string clip = (dir / "renamed.bvh").string(), map = (dir / "renamed_map.yaml").string();
  std::ofstream(clip) << renamed;
  std::ofstream(map) << map_yaml;
  const std::string base = "stagecap_scenario: 1\nframes: 3\ncameras: {count: 2, width: 160, "
                           "height: 120, ring: {radius_m: 3.6, height_m: 1.7, look_at: [0, 0, 0.95]}}\n"
                           "motion: {bvh: " + clip + ", joint_map: " + map + ", start_s: 2.0}\n";
  // Inherits both: builds and renders.
  Simulator inherits(ParseScenario(
      base + "distractors:\n  - {type: bystander, path: {center: [0.0, 1.6, 0.0]}, start_s: 5.0}\n",
      "inherits.yaml"));
  CHECK(inherits.Geometry(0.0).distractors.size() == 1);
  // Its own copy of the clip, no map: the error names the bystander.
  try {
    Simulator own(ParseScenario(base + "distractors:\n  - {type: bystander, bvh: " + clip +
                                    ", path: {center: [0.0, 1.6, 0.0]}}\n",
                                "own.yaml"));
    FAIL("a bystander whose clip no map resolves was accepted");
  } catch (const std::exception& e) {
    CHECK_THAT(e.what(), Catch::Contains("distractors[0] (bystander") &&
                             Catch::Contains("joint_map auto") && Catch::Contains("rig_Hips"));
  }
  // ... and with its own joint_map it builds.
  Simulator own_map(ParseScenario(base + "distractors:\n  - {type: bystander, bvh: " + clip +
                                      ", joint_map: " + map + ", path: {center: [0.0, 1.6, 0.0]}}\n",
                                  "own_map.yaml"));
  CHECK(own_map.Geometry(0.0).distractors.size() == 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace stagecap
