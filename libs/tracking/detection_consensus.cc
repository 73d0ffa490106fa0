#include "tracking/detection_consensus.h"

#include "core/check.h"
#include "core/options.h"

namespace stagecap {

bool DetectionConsensusOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(confirmed_tau_px, 0.0);
  STAGECAP_CHECK_OPTION_GE(drop_min_inliers, 2);
  STAGECAP_CHECK_OPTION_GE(confirm_min_inliers, 2);
  STAGECAP_CHECK_OPTION_GT(confirm_max_error_px, 0.0);
  return true;
}

DetectionConsensusStats ApplyDetectionConsensus(
    const std::vector<Camera>& cameras,
    const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& triangulated,
    double inlier_px, const DetectionConsensusOptions& options,
    std::vector<ViewDetections>* views) {
  STAGECAP_CHECK(views->size() <= cameras.size());
  DetectionConsensusStats stats;
  if (!options.enabled) return stats;
  const double inlier2 = inlier_px * inlier_px;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    const auto& t = triangulated[k];
    if (!t || t->inliers < 2) continue;
    for (size_t v = 0; v < views->size(); ++v) {
      ViewDetections& d = (*views)[v];
      if (d.confidence[k] <= 0) continue;
      const auto uv = cameras[v].Project(t->p_world);
      const bool agrees = uv && (*uv - d.uv[k]).squaredNorm() <= inlier2;
      const bool leg = k >= static_cast<int>(CanonicalJoint::kLHip);
      if (agrees && t->inliers >= options.confirm_min_inliers &&
          t->mean_error_px <= options.confirm_max_error_px && (options.confirm_legs || !leg)) {
        d.tau_px[k] = options.confirmed_tau_px;
        ++stats.confirmed;
      } else if (!agrees && t->inliers >= options.drop_min_inliers) {  // legs too
        d.confidence[k] = 0;
        ++stats.dropped;
      }
    }
  }
  return stats;
}

}  // namespace stagecap
