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
// the estimate follows late): the peak of the normalised cross-correlation
// of the two trajectories (positions less their means, summed over x, y,
// z) over lags -max_lag..max_lag, refined to a fraction of a frame by a
// parabola through the peak and its neighbours. Positions, not velocities:
// a noisy reference (a peer's output) biases a correlation of velocities,
// whose noise is not white after smoothing (measured: a smoothed output
// "led" its own input by 0.6 frames on velocities, 0.03 on positions).
// nullopt when fewer than 10 frames overlap at some lag.
std::optional<double> LagFrames(const std::vector<PoseFrame>& estimate,
                                const std::vector<PoseFrame>& reference, const std::string& joint,
                                int max_lag = 10);

}  // namespace stagecap
