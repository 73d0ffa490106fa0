#pragma once
// Scoring tracked poses against ground truth (SPEC.md "Evaluation
// protocol"): per evaluation joint (LW, RW, LA, RA, N) and over all 19
// canonical joints (ALL), the mean and std of the Euclidean error in cm, the
// PCK curve over 0..100 cm and its AUC; a frame without a joint counts 100 cm
// and is counted as missing. Also the longest run of consecutive
// ground-truth frames with the joint (ALL: any joint) more than
// `off_threshold_cm` off: the failure a mean hides, a limb lost for a
// second. The motion figures (jitter, the wrists' lag) and the comparison
// with a peer's output (no ground truth) live here too, so the CLI, the
// benchmarks and the tests share one implementation. Poses are metres, in
// the world frame of the session; frames are matched by frame number.

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "io/pose_jsonl.h"

namespace stagecap {

struct EvalOptions {
  // An error above this counts a frame as "off" for the longest-run figure
  // (issue 23's 15 cm for more than 5 frames).
  double off_threshold_cm = 15.0;
};

struct JointStats {
  double mean_cm = 0, std_cm = 0, auc = 0;
  int missing = 0, count = 0;  // count: errors (joint-frames) scored
  std::vector<double> pck;     // 101 values: the share within t cm, t = 0..100
  // The longest run of consecutive ground-truth frames in which the joint
  // (ALL: at least one joint) was off by more than off_threshold_cm or
  // missing; 0 when never.
  int longest_off_frames = 0;
};

// Mean, std, PCK and AUC of errors (cm); `missing` of them were misses.
JointStats Stats(const std::vector<double>& errors_cm, int missing);

// Short name -> stats, in the order LW, RW, LA, RA, N, ALL.
using EvalTable = std::vector<std::pair<std::string, JointStats>>;
EvalTable Evaluate(const std::vector<PoseFrame>& ground_truth, const std::vector<PoseFrame>& poses,
                   const EvalOptions& options = {});

// How a pose sequence moves against a reference (ground truth or a peer):
// jitter = mean |acceleration| over the canonical joints (mm/frame^2) next
// to the reference's own, and the wrists' lag behind it (frames; NaN where
// it cannot be measured).
struct MotionStats {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double jitter_mm = kNaN, reference_jitter_mm = kNaN;
  double lag_l_wrist = kNaN, lag_r_wrist = kNaN;
};
double MeanJitter(const std::vector<PoseFrame>& poses);
MotionStats Motion(const std::vector<PoseFrame>& poses, const std::vector<PoseFrame>& reference);

// Against a peer's output instead of ground truth: per canonical joint the
// reference has, the median distance (cm) over the frames both have and
// their number, and the jitter of both.
struct ReferenceJoint {
  std::string joint;
  std::vector<double> median_cm;  // per pose sequence (NaN: no common frame)
  std::vector<int> frames;
  std::vector<double> jitter_mm;  // per pose sequence
  double reference_jitter_mm = MotionStats::kNaN;
};
struct ReferenceComparison {
  std::vector<ReferenceJoint> joints;
  std::vector<double> all_median_cm;  // per pose sequence, over every joint's distances
};
ReferenceComparison CompareWithReference(const std::vector<PoseFrame>& reference,
                                         const std::vector<std::vector<PoseFrame>>& poses);

// The evaluation report of SPEC.md ("Evaluation report"), extended with
// each joint's "missing" and "longest_off_frames", "off_threshold_cm" and
// "motion" (jitter and lag).
nlohmann::json EvalReport(const std::string& method, int frames, const EvalTable& table,
                          const MotionStats& motion, const EvalOptions& options = {});

// The PCK curves (ALL joints) of several methods into one PNG; throws
// std::runtime_error when the file cannot be written.
void PlotPck(const std::vector<std::pair<std::string, EvalTable>>& methods,
             const std::string& path);

}  // namespace stagecap
