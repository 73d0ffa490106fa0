#pragma once
// Left/right swaps of one view's 2D detections, resolved against the model
// before they enter the energy (issue 23). A 2D detector sometimes labels
// the actor's left limbs right (seen from behind, legs crossing), and the
// simulated detections swap whole frames; fed to the fit as they are, such
// a view pulls both wrists across the body. Per view the assignment is
// chosen among: as given, the arms swapped, the legs swapped, both (the
// whole body mirrored): the one whose joints lie nearest the model's
// projection, by a robust sum over the pairs detected on both sides (each
// joint's squared distance in pixels capped at cap_px^2, times its
// confidence). Another assignment than the
// given one is taken only when it is cheaper by `margin` (relative), so a
// model that is itself off needs a clear case to flip anything.

#include <array>

#include <Eigen/Core>

#include "core/joints.h"
#include "tracking/energy.h"

namespace stagecap {

struct LeftRightOptions {
  bool enabled = true;
  double cap_px = 60;   // > 0: a joint farther than this from the model counts this much
  double margin = 0.5;  // [0, 1): the swap must cut the cost by this share
  // Also the arms alone or the legs alone. Off: only the whole body mirrored
  // (a single chain "swapped" against a model whose limb has drifted is how
  // a wrong prediction locks in: detector_dropout 5.00 -> 7.52 cm with it).
  bool single_chains = false;
  // Left/right pairs (of 7) detected on both sides that the decision needs.
  int min_pairs = 4;
  bool Check() const;
};

// Which chains a view's detections had swapped (bit 1: arms, bit 2: legs).
enum LeftRightSwap : int { kNoSwap = 0, kArmsSwapped = 1, kLegsSwapped = 2, kBodySwapped = 3 };

// model_uv[k] / model_valid[k]: where the model puts canonical joint k in
// this view (pixels), and whether it projects at all. Swaps `detections` in
// place when that is clearly better; returns what it swapped.
LeftRightSwap ResolveLeftRight(const std::array<Eigen::Vector2d, kNumCanonicalJoints>& model_uv,
                               const std::array<bool, kNumCanonicalJoints>& model_valid,
                               const LeftRightOptions& options, ViewDetections* detections);

}  // namespace stagecap
