#pragma once
// VMC output: the skeleton stream as the Virtual Motion Capture protocol
// (https://protocol.vmc.info), OSC over UDP, the "Marionette" side that
// VSeeFace, Warudo, VMC4U / VMC4UE, VMC4B and Godot receivers read.
//
// VmcMapping turns a stream frame (stream_codec.h; world frame of the
// calibration: right-handed, z up, metres) into the Unity humanoid bones of
// the protocol, in Unity's frame: left-handed, y up, x right, z forward
// (the actor at rest faces +z). A vector maps as (x, y, z)_unity =
// (x, z, y)_world; a rotation R as S R S with S that swap. The sent
// rotations are LOCAL (relative to the Unity parent bone), the identity
// being the T-pose rest, as a normalised (VRM) humanoid has it; stagecap's
// joint frames are aligned with the world at rest, so the local rotation of
// bone B under parent P is R_world[P]^T R_world[B]. Positions are metres:
// a bone's is its head relative to the parent's, in the parent's frame (so
// the rest bone vector); Hips' is the pelvis in the studio, under a root
// at the Unity origin with identity rotation (/VMC/Ext/Root/Pos).
//
// Bones (stagecap joint): Hips (pelvis), Spine (spine), Chest (chest),
// UpperChest (none: the chest's frame, half-way to the neck, local rotation
// identity), Neck, Head, Left/Right Shoulder (clavicle), UpperArm
// (shoulder), LowerArm (elbow), Hand (wrist), UpperLeg (hip), LowerLeg
// (knee), Foot (ankle), Toes (toe).
//
// VmcSender (vmc_sender.h) encodes a VmcFrame as one OSC bundle with liblo.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "stagecap.pb.h"

namespace stagecap {

inline constexpr int kVmcDefaultPort = 39539;

struct VmcBone {
  std::string name;                                  // Unity HumanBodyBones name
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // Unity frame, m, in the parent's frame
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // Unity frame, local
};

struct VmcFrame {
  bool tracking = false;   // false: the tracker is searching (no bones)
  double time_s = 0;       // the frame's capture time, s from the stream's start
  std::vector<VmcBone> bones;  // VmcMapping::bone_names() order; empty when searching
};

// Unity's frame from the studio's (a reflection: swaps y and z).
Eigen::Vector3d UnityFromWorld(const Eigen::Vector3d& v_world);
Eigen::Matrix3d UnityFromWorld(const Eigen::Matrix3d& R_world);

class VmcMapping {
 public:
  // Which stream joints drive which bones, from the header. Throws
  // std::invalid_argument naming the missing joint when the header's
  // skeleton lacks one of the mapped joints.
  explicit VmcMapping(const stream::v1::StreamHeader& header);

  // Throws std::invalid_argument when the frame's joints do not match the
  // header (count).
  VmcFrame Map(const stream::v1::SkeletonFrame& frame) const;

  // The bones in the order Map returns them (parents before children), and
  // each one's parent index (-1 for Hips).
  const std::vector<std::string>& bone_names() const { return names_; }
  const std::vector<int>& bone_parents() const { return parents_; }
  // Each bone's rest vector from its parent (Unity frame, m; Hips: the rest
  // pelvis height above the origin).
  const std::vector<Eigen::Vector3d>& rest_positions() const { return rest_; }

 private:
  std::vector<std::string> names_;
  std::vector<int> parents_;
  std::vector<int> joint_;  // stream joint index, -1 for UpperChest
  std::vector<Eigen::Vector3d> rest_;
  int num_stream_joints_ = 0;
  std::vector<int> stream_parents_;
  int chest_ = -1;                         // UpperChest hangs off this stream joint
  Eigen::Vector3d upper_chest_offset_m_;   // from the chest, in its frame (world axes at rest)
};

}  // namespace stagecap
