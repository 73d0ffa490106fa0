#include "calibration/reprojection_check.h"

#include <random>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "core/calibration_io.h"
#include "core/camera_ring.h"
#include "support/shared_data.h"
#include "core/random.h"

namespace stagecap {
namespace {

TEST_CASE("there are 24 axis-aligned rotations") {
  const auto rotations = AxisAlignedRotations();
  CHECK(rotations.size() == 24);
  for (const auto& r : rotations) {
    CHECK((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() == 0);
    CHECK(r.determinant() == Approx(1.0));
  }
  Eigen::Matrix3d pose2sim;
  pose2sim << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  CHECK(DescribeAxisAlignment(pose2sim) == "world (x, y, z) = points (y, z, x)");
}

// Synthetic: points written in Pose2Sim's [Z, X, Y] convention, keypoints are
// their projections with 2 px noise, plus a bystander in every frame.
TEST_CASE("the reprojection check finds the axis convention and the error level") {
  const auto cams = MakeCameraRing(CameraRingOptions{});
  const std::vector<std::string>& names = KeypointNames(KeypointLayout::kBody25B);
  TrcData trc;
  trc.marker_names = {"RHip",   "LHip",   "Neck",   "Head", "RWrist",
                      "LWrist", "RAnkle", "LAnkle", "Tail"};
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::vector<OpenPoseSequence> keypoints(cams.size());
  for (int f = 0; f < 30; ++f) {
    std::vector<std::optional<Eigen::Vector3d>> row;
    std::vector<Eigen::Vector3d> world;
    for (size_t m = 0; m < trc.marker_names.size(); ++m) {
      const Eigen::Vector3d d = DrawVector<3>(u, rng);
      const Eigen::Vector3d p_world(d.x(), 0.5 * d.y(), 1.0 + d.z());
      world.push_back(p_world);
      row.emplace_back(Eigen::Vector3d(p_world.z(), p_world.x(), p_world.y()));
    }
    trc.positions.push_back(row);
    trc.frame_numbers.push_back(f + 1);
    trc.times_s.push_back(f / 60.0);
    for (size_t c = 0; c < cams.size(); ++c) {
      OpenPosePerson actor, bystander;
      actor.keypoints.resize(names.size());
      bystander.keypoints.resize(names.size());
      for (size_t m = 0; m + 1 < trc.marker_names.size(); ++m) {
        const int k = std::find(names.begin(), names.end(), trc.marker_names[m]) - names.begin();
        const Eigen::Vector2d uv = *cams[c].Project(world[m]);
        actor.keypoints[k] = {uv + DrawVector<2>(noise, rng), 0.9};
        bystander.keypoints[k] = {uv + Eigen::Vector2d(150, 10), 0.9};
      }
      keypoints[c].frames.push_back({bystander, actor});
    }
  }
  const auto result = RunReprojectionCheck(cams, trc, keypoints, KeypointLayout::kBody25B, {});
  CHECK(result.alignment == "world (x, y, z) = points (y, z, x)");
  CHECK(result.overall_median_px < 4.0);
  CHECK(result.runner_up_median_px > 10 * result.overall_median_px);
  REQUIRE(result.per_camera.size() == 4);
  for (const auto& s : result.per_camera) {
    CHECK(s.count == 30 * 8);
    CHECK(s.median_px > 1.0);  // 2 px noise: median of |n| is ~2.35 px
    CHECK(s.median_px < 4.0);
  }
  CHECK(result.unmatched_markers == std::vector<std::string>{"Tail"});
}

// The real-data check of the camera model: Pose2Sim's triangulated markers
// against the OpenPose keypoints they were triangulated from.
TEST_CASE("Pose2Sim markers reproject onto the OpenPose keypoints") {
  const auto root = STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single");
  if (root.empty()) return;
  const auto cams = ReadCalibration(root / "calibration/Calib_qualisys.toml");
  const TrcData trc = ReadTrc(root / "pose2sim_3d/S00_P00_T01_BalancingTrial_0-100.trc");
  std::vector<OpenPoseSequence> keypoints;
  for (int c = 1; c <= 4; ++c) {
    keypoints.push_back(
        ReadOpenPoseDirectory(root / fmt::format("openpose_2d_associated/cam{:02d}_json", c)));
  }
  const auto result = RunReprojectionCheck(cams, trc, keypoints, KeypointLayout::kBody25B, {});
  INFO(result.alignment);
  // Y-up .trc: trc (x, y, z) = world (y, z, x), found by reprojection.
  CHECK(result.alignment == "world (x, y, z) = points (z, x, y)");
  for (const auto& s : result.per_camera) {
    INFO(s.name << ": median " << s.median_px << " px over " << s.count);
    CHECK(s.count > 1000);
    CHECK(s.median_px > 1.0);
    CHECK(s.median_px < 30.0);
  }
  CHECK(result.runner_up_median_px > 150.0);
  // Without the alignment (identity) the error is what a wrong convention gives.
  ReprojectionCheckOptions identity;
  identity.search_axis_alignment = false;
  const auto wrong = RunReprojectionCheck(cams, trc, keypoints, KeypointLayout::kBody25B, identity);
  CHECK(wrong.overall_median_px > 150.0);
}

}  // namespace
}  // namespace stagecap
