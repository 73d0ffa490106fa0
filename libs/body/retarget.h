#pragma once
// Retargeting BVH clips onto a stagecap skeleton, and exporting skeleton
// motion as BVH.
//
// Joint maps say which BVH joint drives each of our joints (YAML: `our_joint:
// BvhJoint` or `our_joint: [Candidate1, Candidate2]`, first present wins).
// Built-in maps: "cmu" (CMU names: Hips, LeftUpLeg, LeftForeArm, ...),
// "3dsmax" (Hips, LeftHip, LeftKnee, LeftCollar, LeftElbow, ...) and
// "stagecap" (our own BVH export).
//
// Retargeting transfers rotations, not positions: every mapped joint gets the
// world rotation of its BVH joint, corrected once for the different rest
// poses (the rotation aligning our rest bone directions with the clip's, e.g.
// T-pose vs arms-down) and per frame for bones that span several BVH joints.
// The DOFs of each joint are then fitted to that rotation (projected
// Gauss-Newton within the joint limits, warm-started from the previous
// frame), and refined by a joint IK on bone directions so that hinges
// (elbows, knees) follow limbs whose twist the clip encodes differently.
// Bone lengths stay the actor's own; the root translation is scaled by
// the ratio of the actor's leg length to the clip's.
//
// Frames: BVH files are y-up with the actor facing +z and its left at +x
// (CMU); `world_from_bvh` maps that to stagecap's world (z up, facing +y,
// left at -x).

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "body/bvh.h"
#include "body/skeleton.h"

namespace stagecap {

struct JointMap {
  // our joint name -> candidate BVH joint names, in preference order
  std::vector<std::pair<std::string, std::vector<std::string>>> entries;
};

JointMap BuiltinJointMap(const std::string& name);  // "cmu" | "3dsmax"; throws otherwise
JointMap StagecapJointMap(const Skeleton& skeleton);
// Throws std::runtime_error naming `source` and the entry.
JointMap ParseJointMapYaml(const std::string& yaml_text, const std::string& source);
JointMap ReadJointMap(const std::string& name_or_path);  // built-in name or YAML file
// The built-in map resolving the most joints of `clip`.
JointMap DetectJointMap(const BvhClip& clip, std::string* name = nullptr);

// BVH joint index per skeleton joint (-1: not driven). Throws when the
// pelvis is unmapped or a BVH joint drives two of our joints.
std::vector<int> ResolveJointMap(const JointMap& map, const Skeleton& skeleton,
                                 const BvhClip& clip);

// The default: BVH (x left, y up, z forward) -> world (x right, y forward, z up).
Eigen::Matrix3d DefaultWorldFromBvh();

struct RetargetOptions {
  Eigen::Matrix3d world_from_bvh = DefaultWorldFromBvh();
  // Metres per BVH unit for the root translation; <= 0: the ratio of the
  // actor's leg length to the clip's leg length (keeps the feet on the floor).
  double translation_scale = 0.0;
  bool clamp_to_limits = true;
  int fit_iterations = 12;       // Gauss-Newton iterations per joint and frame, >= 1
  double direction_weight = 10;  // child-bone direction vs full rotation agreement, > 0
  // Joint IK on bone directions after the rotation transfer (see Retarget).
  int refine_iterations = 6;            // 0 disables
  double refine_regularization = 0.05;  // pull towards the rotation transfer, per radian
  bool Check() const;
};

struct RetargetResult {
  std::vector<Eigen::VectorXd> poses;  // one DOF vector per clip frame
  double frame_time_s = 0;
  double translation_scale = 0;  // metres per BVH unit actually used
  std::vector<int> bvh_joint;    // ResolveJointMap's result
};

RetargetResult Retarget(const BvhClip& clip, const Skeleton& skeleton, const JointMap& map,
                        const RetargetOptions& options = {});

// Sets the bone lengths of `skeleton` to the clip's (rest distances between
// the mapped BVH joints, times `metres_per_unit`), keeping our rest
// directions. Bones whose ends are not both mapped keep their length.
void FitBoneLengthsToClip(const BvhClip& clip, const JointMap& map, double metres_per_unit,
                          Skeleton* skeleton);

// Our motion as a BVH clip (y-up, centimetres by default; rotations ZXY);
// leaf joints become End Sites (named "<parent>_end" when read back).
BvhClip SkeletonMotionToBvh(const Skeleton& skeleton, const std::vector<Eigen::VectorXd>& poses,
                            double frame_time_s, double units_per_m = 100.0,
                            const Eigen::Matrix3d& world_from_bvh = DefaultWorldFromBvh());

}  // namespace stagecap
