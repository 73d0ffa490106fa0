#pragma once
// How a pose sequence moves, for scoring output smoothing (stagecap eval):
// jitter and lag of one joint's trajectory. Poses are SPEC.md pose files
// (world, metres), indexed by their frame numbers; frames missing from a
// file, or without the joint, are skipped (a metric never bridges a gap).

#include <optional>
#include <string>
#include <vector>

#include "io/pose_jsonl.h"

namespace stagecap {

// Mean |p(t+1) - 2 p(t) + p(t-1)| over the frames t that have both
// neighbours, in mm/frame^2 (the frame-to-frame acceleration); nullopt when
// no frame has them.
std::optional<double> MeanAccelerationMm(const std::vector<PoseFrame>& poses,
                                         const std::string& joint);

// The lag of `estimate` behind `reference` for one joint, in frames (> 0:
// the estimate follows late): the peak of the cross-correlation of the two
// trajectories' frame-to-frame velocities (summed over x, y, z; velocities,
// not positions, so the slow drift of a trajectory does not flatten the
// peak) over lags -max_lag..max_lag, refined to a fraction of a frame by a
// parabola through the peak and its neighbours. nullopt when fewer than
// 10 velocity pairs overlap.
std::optional<double> LagFrames(const std::vector<PoseFrame>& estimate,
                                const std::vector<PoseFrame>& reference, const std::string& joint,
                                int max_lag = 10);

}  // namespace stagecap
