#pragma once
// Self-penetration of the body's limbs (issue 23): the SoG balls (sog.h: a
// Gaussian stands for a ball of radius sigma) of body parts that cannot
// pass through each other should not overlap:
//   E = sum_{(i, j) in pairs} max(0, c (sigma_i + sigma_j) - |c_i - c_j|)^2   (m^2)
// over the pairs of SelfPenetrationPairs, c = radius_scale, c_i the world
// centres. The pairs: left leg x right leg, left arm x right arm, and each
// forearm and hand x the torso and the other arm's upper arm. Two limbs that
// share a material are where the label term alone would let one limb slide
// into its sibling's pixels (a lost leg onto the other leg); this term keeps
// them apart in 3D. Parts by the skeleton's joint names (l_/r_ hip, knee,
// ankle, toe: legs; shoulder: upper arm; elbow, wrist, hand: forearm and
// hand; pelvis, spine, chest: torso), a joint of another name by its
// nearest named ancestor.

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "body/skeleton.h"
#include "body/sog.h"

namespace stagecap {

struct SelfPenetrationOptions {
  // >= 0; 0 = off. Against the tracker's per-view terms (each in [0, 1]
  // times its weight; a detection confirmed by other views can cost up to
  // (20 / 8)^2 of an ordinary one): 1 cm of penetration costs weight x 1e-4.
  double weight = 300.0;
  // > 0: the share of the balls' radii that may not overlap. The SoG balls
  // of neighbouring parts touch at rest (thighs at the crotch, an arm
  // hanging at the side), so not the whole radius.
  double radius_scale = 0.7;
  bool Check() const;
};

// Gaussian index pairs (into sog.gaussians) that must not overlap.
std::vector<std::pair<int, int>> SelfPenetrationPairs(const SogBody& sog, const Skeleton& skeleton);

// E above at `state`; gradient (size num_dofs, overwritten) when non-null.
double SelfPenetrationEnergy(const SogBody& sog, const Skeleton& skeleton,
                             const SkeletonState& state,
                             const std::vector<std::pair<int, int>>& pairs, double radius_scale,
                             Eigen::VectorXd* gradient);

}  // namespace stagecap
