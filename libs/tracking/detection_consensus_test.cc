#include "tracking/detection_consensus.h"

#include <catch2/catch.hpp>

#include "core/camera_ring.h"

namespace stagecap {
namespace {

// Detections of one joint at p_world in every camera, exact.
std::vector<ViewDetections> Exact(const std::vector<Camera>& cams, int k,
                                  const Eigen::Vector3d& p_world) {
  std::vector<ViewDetections> views(cams.size());
  for (size_t c = 0; c < cams.size(); ++c) {
    views[c].uv[k] = *cams[c].Project(p_world);
    views[c].confidence[k] = 0.9;
  }
  return views;
}

}  // namespace

TEST_CASE("consensus widens confirmed detections and drops the one that contradicts them") {
  CameraRingOptions ring;
  ring.num_cameras = 4;
  const std::vector<Camera> cams = MakeCameraRing(ring);
  const int k = static_cast<int>(CanonicalJoint::kLWrist);
  const Eigen::Vector3d p(0.2, 0.1, 1.1);
  std::vector<ViewDetections> views = Exact(cams, k, p);
  views[2].uv[k] += Eigen::Vector2d(60, -40);  // an outlier in one view
  const RobustTriangulationOptions tri_options;
  const auto tri = TriangulateFrame(cams, views, tri_options);
  REQUIRE(tri[k]);
  CHECK(tri[k]->inliers == 3);
  DetectionConsensusOptions o;
  const DetectionConsensusStats stats =
      ApplyDetectionConsensus(cams, tri, tri_options.inlier_px, o, &views);
  CHECK(stats.confirmed == 3);
  CHECK(stats.dropped == 1);
  CHECK(views[2].confidence[k] == 0);
  for (int v : {0, 1, 3}) {
    CHECK(views[v].tau_px[k] == o.confirmed_tau_px);
    CHECK(views[v].confidence[k] == 0.9);
  }
  // A leg joint: dropped against the consensus all the same, confirmed only
  // with confirm_legs.
  const int ankle = static_cast<int>(CanonicalJoint::kLAnkle);
  for (bool legs : {false, true}) {
    std::vector<ViewDetections> leg = Exact(cams, ankle, Eigen::Vector3d(0.1, 0.0, 0.1));
    leg[1].uv[ankle] += Eigen::Vector2d(0, 70);
    DetectionConsensusOptions lo;
    lo.confirm_legs = legs;
    const auto s = ApplyDetectionConsensus(cams, TriangulateFrame(cams, leg, tri_options),
                                           tri_options.inlier_px, lo, &leg);
    CHECK(s.dropped == 1);
    CHECK(s.confirmed == (legs ? 3 : 0));
    CHECK(leg[0].tau_px[ankle] == (legs ? lo.confirmed_tau_px : 0.0));
  }
  // Other joints were not detected: untouched.
  CHECK(views[0].tau_px[static_cast<int>(CanonicalJoint::kRWrist)] == 0);
}

TEST_CASE("consensus leaves a disagreeing pair and unconfirmed joints alone") {
  CameraRingOptions ring;
  ring.num_cameras = 4;
  const std::vector<Camera> cams = MakeCameraRing(ring);
  const int k = static_cast<int>(CanonicalJoint::kRElbow);
  const Eigen::Vector3d p(-0.1, 0.2, 1.2);
  // Two views only, and they disagree: no consensus, nothing changes.
  std::vector<ViewDetections> views = Exact(cams, k, p);
  views[2].confidence[k] = views[3].confidence[k] = 0;
  views[1].uv[k] += Eigen::Vector2d(0, 80);  // off the (horizontal) epipolar line
  const RobustTriangulationOptions tri_options;
  auto tri = TriangulateFrame(cams, views, tri_options);
  const auto before = views;
  DetectionConsensusStats stats =
      ApplyDetectionConsensus(cams, tri, tri_options.inlier_px, {}, &views);
  CHECK(stats.confirmed == 0);
  CHECK(stats.dropped == 0);
  CHECK(views[0].confidence[k] == before[0].confidence[k]);
  CHECK(views[1].confidence[k] == before[1].confidence[k]);
  // Three views, one off: only 2 agree, so the third is kept (either could be wrong
  // with drop_min_inliers 3), the agreeing two are confirmed.
  views = Exact(cams, k, p);
  views[3].confidence[k] = 0;
  views[1].uv[k] += Eigen::Vector2d(0, 80);  // off the (horizontal) epipolar line
  tri = TriangulateFrame(cams, views, tri_options);
  REQUIRE(tri[k]);
  REQUIRE(tri[k]->inliers == 2);
  stats = ApplyDetectionConsensus(cams, tri, tri_options.inlier_px, {}, &views);
  CHECK(stats.confirmed == 2);
  CHECK(stats.dropped == 0);
  CHECK(views[1].confidence[k] > 0);
  CHECK(views[1].tau_px[k] == 0);
  // Three views needed to confirm: the pair is not.
  views = Exact(cams, k, p);
  views[3].confidence[k] = 0;
  views[1].uv[k] += Eigen::Vector2d(0, 80);
  DetectionConsensusOptions three;
  three.confirm_min_inliers = 3;
  stats = ApplyDetectionConsensus(cams, tri, tri_options.inlier_px, three, &views);
  CHECK(stats.confirmed == 0);
  // Disabled: nothing changes.
  views = Exact(cams, k, p);
  DetectionConsensusOptions off;
  off.enabled = false;
  stats = ApplyDetectionConsensus(cams, tri, tri_options.inlier_px, off, &views);
  CHECK(stats.confirmed == 0);
  CHECK(views[0].tau_px[k] == 0);
}

}  // namespace stagecap
