#include "calibration/reprojection_check.h"

#include <algorithm>
#include <limits>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "core/options.h"

namespace stagecap {
namespace {

struct Pair {
  int marker;
  int keypoint;
};

ReprojectionStats Summarize(std::string name, std::vector<double> errors) {
  ReprojectionStats s;
  s.name = std::move(name);
  s.count = static_cast<int>(errors.size());
  if (errors.empty()) return s;
  std::sort(errors.begin(), errors.end());
  const auto at = [&](double q) {
    const double pos = q * (errors.size() - 1);
    const size_t lo = static_cast<size_t>(pos);
    const size_t hi = std::min(lo + 1, errors.size() - 1);
    return errors[lo] + (pos - lo) * (errors[hi] - errors[lo]);
  };
  s.median_px = at(0.5);
  s.p90_px = at(0.9);
  double sum = 0;
  for (double e : errors) sum += e;
  s.mean_px = sum / errors.size();
  return s;
}

// errors[camera][pair] for one alignment; picks the best-matching person.
struct Evaluation {
  std::vector<std::vector<double>> per_camera;
  std::vector<std::vector<double>> per_pair;
  double median = std::numeric_limits<double>::infinity();
};

Evaluation Evaluate(const std::vector<Camera>& cameras, const TrcData& points,
                    const std::vector<OpenPoseSequence>& keypoints, const std::vector<Pair>& pairs,
                    const Eigen::Matrix3d& world_from_points, double min_confidence) {
  Evaluation ev;
  ev.per_camera.resize(cameras.size());
  ev.per_pair.resize(pairs.size());
  std::vector<double> all;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const int frames = std::min<int>(points.num_frames(), keypoints[c].frames.size());
    for (int f = 0; f < frames; ++f) {
      // Project this frame's markers once.
      std::vector<std::optional<Eigen::Vector2d>> projected(pairs.size());
      for (size_t p = 0; p < pairs.size(); ++p) {
        const auto& x = points.positions[f][pairs[p].marker];
        if (x) projected[p] = cameras[c].Project(world_from_points * *x);
      }
      // The person closest to the projection (median over joints).
      std::vector<double> best_errors;
      std::vector<int> best_pairs;
      double best_median = std::numeric_limits<double>::infinity();
      for (const OpenPosePerson& person : keypoints[c].frames[f]) {
        std::vector<double> errors;
        std::vector<int> used;
        for (size_t p = 0; p < pairs.size(); ++p) {
          if (!projected[p] || pairs[p].keypoint >= static_cast<int>(person.keypoints.size()))
            continue;
          const Keypoint2d& k = person.keypoints[pairs[p].keypoint];
          if (k.confidence < min_confidence) continue;
          errors.push_back((*projected[p] - k.uv).norm());
          used.push_back(static_cast<int>(p));
        }
        if (errors.empty()) continue;
        std::vector<double> sorted = errors;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        if (sorted[sorted.size() / 2] < best_median) {
          best_median = sorted[sorted.size() / 2];
          best_errors = std::move(errors);
          best_pairs = std::move(used);
        }
      }
      for (size_t i = 0; i < best_errors.size(); ++i) {
        ev.per_camera[c].push_back(best_errors[i]);
        ev.per_pair[best_pairs[i]].push_back(best_errors[i]);
        all.push_back(best_errors[i]);
      }
    }
  }
  if (!all.empty()) {
    std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
    ev.median = all[all.size() / 2];
  }
  return ev;
}

}  // namespace

bool ReprojectionCheckOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(min_confidence, 0.0);
  STAGECAP_CHECK_OPTION_LE(min_confidence, 1.0);
  STAGECAP_CHECK_OPTION(std::abs(world_from_points.determinant() - 1.0) < 1e-6);
  return true;
}

std::vector<Eigen::Matrix3d> AxisAlignedRotations() {
  std::vector<Eigen::Matrix3d> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& perm : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
      for (int row = 0; row < 3; ++row) r(row, perm[row]) = (signs >> row) & 1 ? -1.0 : 1.0;
      if (r.determinant() > 0) out.push_back(r);
    }
  }
  return out;
}

std::string DescribeAxisAlignment(const Eigen::Matrix3d& r) {
  const char* axes = "xyz";
  std::vector<std::string> parts;
  for (int row = 0; row < 3; ++row) {
    std::string term;
    for (int col = 0; col < 3; ++col) {
      if (r(row, col) == 1.0) term = std::string(1, axes[col]);
      if (r(row, col) == -1.0) term = std::string("-") + axes[col];
    }
    parts.push_back(term.empty() ? "?" : term);
  }
  return fmt::format("world (x, y, z) = points ({})", fmt::join(parts, ", "));
}

ReprojectionCheckResult RunReprojectionCheck(const std::vector<Camera>& cameras,
                                             const TrcData& points,
                                             const std::vector<OpenPoseSequence>& keypoints,
                                             KeypointLayout layout,
                                             const ReprojectionCheckOptions& options) {
  ThrowIfInvalid(options, "ReprojectionCheckOptions");
  if (keypoints.size() != cameras.size()) {
    throw std::invalid_argument(
        fmt::format("{} keypoint sequences for {} cameras", keypoints.size(), cameras.size()));
  }
  ReprojectionCheckResult result;
  const std::vector<std::string>& names = KeypointNames(layout);
  std::vector<Pair> pairs;
  for (size_t m = 0; m < points.marker_names.size(); ++m) {
    const auto it = std::find(names.begin(), names.end(), points.marker_names[m]);
    if (it == names.end()) {
      result.unmatched_markers.push_back(points.marker_names[m]);
    } else {
      pairs.push_back({static_cast<int>(m), static_cast<int>(it - names.begin())});
    }
  }
  if (pairs.empty()) {
    throw std::invalid_argument("no marker of the points file has a keypoint of the same name");
  }

  std::vector<Eigen::Matrix3d> candidates =
      options.search_axis_alignment ? AxisAlignedRotations()
                                    : std::vector<Eigen::Matrix3d>{options.world_from_points};
  Evaluation best;
  double runner_up = std::numeric_limits<double>::infinity();
  for (const Eigen::Matrix3d& r : candidates) {
    Evaluation ev = Evaluate(cameras, points, keypoints, pairs, r, options.min_confidence);
    if (ev.median < best.median) {
      runner_up = best.median;
      best = std::move(ev);
      result.world_from_points = r;
    } else {
      runner_up = std::min(runner_up, ev.median);
    }
  }
  if (!std::isfinite(best.median)) {
    throw std::invalid_argument("no keypoint could be paired with a projected point");
  }
  result.alignment = DescribeAxisAlignment(result.world_from_points);
  result.overall_median_px = best.median;
  result.runner_up_median_px = options.search_axis_alignment ? runner_up : -1;
  for (size_t c = 0; c < cameras.size(); ++c) {
    result.per_camera.push_back(Summarize(cameras[c].name, best.per_camera[c]));
  }
  for (size_t p = 0; p < pairs.size(); ++p) {
    result.per_joint.push_back(Summarize(points.marker_names[pairs[p].marker], best.per_pair[p]));
  }
  return result;
}

}  // namespace stagecap
