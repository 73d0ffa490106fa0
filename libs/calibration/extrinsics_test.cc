#include "calibration/extrinsics.h"

#include <fstream>
#include <iostream>
#include <random>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "calibration/report.h"
#include "core/camera_ring.h"
#include "core/joints.h"
#include "sim/board_render.h"
#include "sim/simulator.h"
#include "core/random.h"

namespace stagecap {
namespace {

std::vector<Camera> Ring(int n, double radius = 3.6, double height = 1.7) {
  CameraRingOptions o;
  o.num_cameras = n;
  o.radius_m = radius;
  o.height_m = height;
  o.look_at_world = Eigen::Vector3d(0, 0, 0.95);
  o.start_angle_deg = 30;
  o.horizontal_fov_deg = 62;
  o.distortion = {-0.08, 0.01, 0, 0, 0};
  return MakeCameraRing(o);
}

// Cameras with their poses scrambled (intrinsics kept): what the methods start from.
std::vector<Camera> Unposed(std::vector<Camera> cams) {
  for (Camera& c : cams) c.cam_from_world = Rigid3d();
  return cams;
}

Eigen::Vector2d Noise(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0, sigma);
  return {n(rng), n(rng)};
}

}  // namespace

TEST_CASE("board extrinsics: cameras and floor-board world frame from a board seen by all") {
  const std::vector<Camera> truth = Ring(4, 2.2, 2.0);
  BoardOptions board;
  board.type = BoardType::kCharuco;
  board.cols = 8;
  board.rows = 6;
  board.square_m = 0.1;
  // Frame 0: the board flat on the floor, world origin at its first corner
  // (board z = -world z); then poses tilted towards different cameras.
  std::vector<Rigid3d> poses;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  poses.emplace_back(flip, Eigen::Vector3d::Zero());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int f = 0; f < 12; ++f) {
    const Eigen::Vector3d a = DrawVector<3>(u, rng);  // GCC's order: z first
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.6 * a.x(), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.6 * a.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(3.1 * a.z(), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix() *
                              flip;
    const Eigen::Vector3d t = DrawVector<3>(u, rng);
    poses.emplace_back(r, Eigen::Vector3d(0.3 * t.x() - 0.35, 0.3 * t.y() - 0.25,
                                          0.4 + 0.5 * (t.z() + 1)));
  }
  std::vector<std::vector<BoardDetection>> det(truth.size());
  for (size_t c = 0; c < truth.size(); ++c) {
    for (const Rigid3d& p : poses) {
      BoardDetection d;
      // Only the corners on the side facing the camera are seen.
      const Eigen::Vector3d normal_world = p.RotationMatrix().col(2);
      const Eigen::Vector3d to_cam = truth[c].CenterWorld() - p.translation;
      if (normal_world.dot(to_cam) < 0) {
        for (const auto& [id, uv] : ProjectBoardCorners(truth[c], board, p)) {
          d.ids.push_back(id);
          d.uv.push_back(uv + Noise(rng, 0.2));
        }
      }
      d.found = d.ids.size() >= 6;
      d.image_size = cv::Size(truth[c].width, truth[c].height);
      det[c].push_back(d);
    }
  }
  BoardExtrinsicsOptions opt;
  opt.reference_frame = 0;
  const BoardExtrinsicsResult r = ExtrinsicsFromBoard(Unposed(truth), det, board, opt);
  // No similarity alignment: the world frame itself comes from the floor board.
  const CalibrationComparison cmp = CompareExtrinsics(r.cameras, truth, false);
  for (const auto& e : cmp.cameras) {
    INFO(fmt::format("{}: centre {:.4f} m, rotation {:.4f} deg", e.name, e.center_error_m,
                     e.rotation_error_deg));
    CHECK(e.center_error_m < 0.005);
    CHECK(e.rotation_error_deg < 0.1);
  }
  for (double rms : r.rms_px_per_camera) CHECK(rms < 0.4);
}

TEST_CASE("board extrinsics: a camera that never sees the board is a clear error") {
  const std::vector<Camera> truth = Ring(3);
  BoardOptions board;
  std::vector<std::vector<BoardDetection>> det(3, std::vector<BoardDetection>(2));
  CHECK_THROWS_WITH(ExtrinsicsFromBoard(truth, det, board, {}),
                    Catch::Contains("cam_01 sees the board") && Catch::Contains("none of its 2"));
}

TEST_CASE("scene points file: records and errors with file and line") {
  const auto dir = std::filesystem::temp_directory_path() / "stagecap_points_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "ok.txt")
        << "# known points\npoint a 0 0 0\npoint b 1 0 0.5  # on a stand\n"
           "obs cam_01 a 320.5 240\nobs cam_01 b 400 200\n";
    std::ofstream(dir / "bad.txt") << "point a 0 0 0\nobs cam_01 a 320.5\n";
    std::ofstream(dir / "unknown.txt") << "obs cam_01 z 1 2\n";
  }
  const ScenePoints sp = ReadScenePoints(dir / "ok.txt");
  CHECK(sp.world.size() == 2);
  CHECK(sp.world.at("b").z() == Approx(0.5));
  CHECK(sp.observations.at("cam_01").at("a").x() == Approx(320.5));
  CHECK_THROWS_WITH(ReadScenePoints(dir / "bad.txt"),
                    Catch::Contains("bad.txt:2") && Catch::Contains("obs CAMERA POINT U V"));
  CHECK_THROWS_WITH(ReadScenePoints(dir / "unknown.txt"), Catch::Contains("point 'z'"));
}

TEST_CASE("points extrinsics: PnP from known scene points") {
  const std::vector<Camera> truth = Ring(3);
  ScenePoints sp;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.5, 1.5), h(0, 2.2);
  for (int i = 0; i < 12; ++i) {
    const double z = h(rng), y = u(rng), x = u(rng);  // GCC's order (core/random.h)
    sp.world[fmt::format("p{}", i)] = Eigen::Vector3d(x, y, z);
  }
  for (const Camera& c : truth) {
    for (const auto& [name, p] : sp.world) {
      const auto uv = c.Project(p);
      if (uv && c.IsInImage(*uv)) sp.observations[c.name][name] = *uv + Noise(rng, 0.3);
    }
  }
  const PointsExtrinsicsResult r = ExtrinsicsFromPoints(Unposed(truth), sp);
  const CalibrationComparison cmp = CompareExtrinsics(r.cameras, truth, false);
  CHECK(cmp.max_center_error_m < 0.02);
  CHECK(cmp.max_rotation_error_deg < 0.3);
  sp.observations["cam_02"].clear();
  CHECK_THROWS_WITH(ExtrinsicsFromPoints(Unposed(truth), sp),
                    Catch::Contains("cam_02 observes 0 known points"));
}

// A person walking through the stage (the simulator's actor and motion, no
// rendering): joints projected with the simulator's default detection noise
// (2 px) plus 2 % outliers, then the person calibration against the truth.
TEST_CASE("person extrinsics from simulated joint detections match the truth") {
  Scenario scenario = LoadScenario("stage_lights");
  if (!std::filesystem::exists(scenario.motion.bvh)) {
    std::cout << "SKIPPED: " << scenario.motion.bvh << " is absent (assimp-testmodels)\n";
    return;
  }
  const Simulator sim(scenario);
  const std::vector<Camera>& truth = sim.cameras();
  PersonDetections det;
  for (auto n : kCanonicalJointNames) det.joint_names.emplace_back(n);
  det.per_camera.resize(truth.size());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(0, 1);
  const int frames = 150;
  for (int f = 0; f < frames; ++f) {
    const double t = 2.0 * f / sim.fps();
    const auto joints = sim.actor().skeleton.CanonicalPositions(
        sim.actor().skeleton.ForwardKinematics(sim.PoseAt(t)));
    for (size_t c = 0; c < truth.size(); ++c) {
      for (int j = 0; j < kNumCanonicalJoints; ++j) {
        const auto uv = truth[c].Project(joints[j]);
        if (!uv || !truth[c].IsInImage(*uv)) continue;
        Eigen::Vector2d d = *uv + Noise(rng, 2.0);
        if (u01(rng) < 0.02)
          d += 60 * DrawVector<2>(u01, rng) - Eigen::Vector2d(30, 30);
        det.per_camera[c].push_back({f, j, d, 0.9});
      }
    }
  }
  PersonExtrinsicsOptions opt;
  opt.top_joint_height_m = 1.6;
  const PersonExtrinsicsResult r = ExtrinsicsFromPerson(Unposed(truth), det, opt);
  const CalibrationComparison cmp = CompareExtrinsics(r.cameras, truth, true);
  for (const auto& e : cmp.cameras) {
    std::cout << fmt::format("person, simulated: {}: centre {:.2f} cm, rotation {:.3f} deg\n",
                             e.name, 100 * e.center_error_m, e.rotation_error_deg);
    INFO(fmt::format("{}: centre {:.4f} m, rotation {:.4f} deg", e.name, e.center_error_m,
                     e.rotation_error_deg));
    CHECK(e.center_error_m < 0.02);
    CHECK(e.rotation_error_deg < 0.5);
  }
  // The world frame is z up: camera heights are close to the truth's 1.7 m (up to the scale).
  for (const Camera& c : r.cameras) {
    CHECK(c.CenterWorld().z() / cmp.truth_from_estimate.scale == Approx(1.7).margin(0.15));
  }
  for (double rms : r.rms_px_per_camera) CHECK(rms < 3.5);

  // Too little data: one frame is not enough for any pair.
  PersonDetections few = det;
  for (auto& v : few.per_camera) {
    v.erase(std::remove_if(v.begin(), v.end(), [](const auto& d) { return d.frame > 0; }), v.end());
  }
  CHECK_THROWS_WITH(ExtrinsicsFromPerson(Unposed(truth), few, opt),
                    Catch::Contains("no camera pair shares 30"));
}

TEST_CASE("reprojection report: exact data has zero error, a moved camera shows") {
  std::vector<Camera> cams = Ring(3);
  std::vector<std::vector<KeyedObservation>> obs(3);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    // One draw a statement: the order of a call's arguments is unspecified
    // (GCC and Clang differ); this is the order GCC gave the test.
    const double z = 1 + u(rng);
    const double y = u(rng);
    const double x = u(rng);
    const Eigen::Vector3d p(x, y, z);
    for (int c = 0; c < 3; ++c) {
      if (auto uv = cams[c].Project(p)) obs[c].push_back({i, *uv});
    }
  }
  const CalibrationReport exact = ComputeReprojectionReport(cams, obs);
  CHECK(exact.points == 200);
  for (const auto& s : exact.cameras) CHECK(s.rms_px < 1e-6);
  cams[1].cam_from_world.translation.x() += 0.02;
  const CalibrationReport moved = ComputeReprojectionReport(cams, obs);
  CHECK(moved.median_px > 1.0);
  const cv::Mat img = DrawCalibrationLayout(cams, moved);
  CHECK(img.cols > 500);
  CHECK(img.type() == CV_8UC3);
}

}  // namespace stagecap
