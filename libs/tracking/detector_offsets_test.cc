#include "tracking/detector_offsets.h"

#include <filesystem>
#include <fstream>
#include <random>

#include <catch2/catch.hpp>

#include "core/camera_ring.h"
#include "core/random.h"

namespace stagecap {
namespace {

TEST_CASE("detector offsets: known offsets recovered from noisy, partly flipped detections") {
  const Skeleton& sk = Skeleton::Default();
  CameraRingOptions ro;
  ro.num_cameras = 4;
  ro.look_at_world = {0, 0, 0.95};
  ro.radius_m = 3.5;
  const std::vector<Camera> cams = MakeCameraRing(ro);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  DetectorJointOffsets truth = ZeroDetectorOffsets();
  for (int k = 0; k < kNumCanonicalJoints; ++k)
    truth[k] = 0.04 * DrawVector<3>(n01, rng);
  std::vector<Eigen::VectorXd> dofs;
  for (int f = 0; f < 40; ++f) {
    Eigen::VectorXd q = sk.RestPose();
    for (int d = 0; d < sk.num_dofs(); ++d)
      if (sk.dofs()[d].type == DofType::kRotation) q(d) = 0.3 * n01(rng);
    dofs.push_back(sk.ClampToLimits(q));
  }
  std::vector<std::vector<ViewDetections>> det(cams.size(), std::vector<ViewDetections>(40));
  std::uniform_real_distribution<double> u01(0, 1);
  for (int f = 0; f < 40; ++f) {
    const SkeletonState s = sk.ForwardKinematics(dofs[f]);
    for (size_t v = 0; v < cams.size(); ++v) {
      for (int k = 0; k < kNumCanonicalJoints; ++k) {
        const auto uv = cams[v].Project(DetectedPoint(sk, s, k, &truth));
        if (!uv) continue;
        det[v][f].uv[k] = *uv + 1.5 * DrawVector<2>(n01, rng);
        if (u01(rng) < 0.05) det[v][f].uv[k] += Eigen::Vector2d(120, -80);  // flips, swaps
        det[v][f].confidence[k] = 0.9;
      }
    }
  }
  DetectorOffsetReport report;
  const DetectorJointOffsets fit = FitDetectorOffsets(sk, cams, dofs, det, {}, &report);
  REQUIRE(report.joints.size() == kNumCanonicalJoints);
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    INFO(report.joints[k].name << ": truth " << truth[k].transpose() << ", fit "
                               << fit[k].transpose());
    CHECK((fit[k] - truth[k]).norm() < 0.005);
    CHECK(report.joints[k].median_after_px < report.joints[k].median_before_px);
    CHECK(report.joints[k].median_after_px < 2.5);
  }
  // File round trip.
  const auto path = std::filesystem::temp_directory_path() / "stagecap_offsets_test.yaml";
  SaveDetectorOffsets(path, fit, "synthetic", "detector_offsets_test");
  const DetectorJointOffsets back = LoadDetectorOffsets(path);
  for (int k = 0; k < kNumCanonicalJoints; ++k) CHECK((back[k] - fit[k]).norm() < 1e-4);
  std::filesystem::remove(path);
}

TEST_CASE("detector offsets file: unknown joints and bad vectors are errors naming the file") {
  const auto path = std::filesystem::temp_directory_path() / "stagecap_offsets_bad.yaml";
  for (const char* body : {"offsets: {l_wirst: [0, 0, 0]}\n", "offsets: {l_wrist: [0, 0]}\n",
                           "offsets: {l_wrist: [2, 0, 0]}\n"}) {
    std::ofstream(path) << body;
    CHECK_THROWS_WITH(LoadDetectorOffsets(path), Catch::Contains("stagecap_offsets_bad.yaml"));
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace stagecap
