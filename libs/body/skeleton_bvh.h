#pragma once
// Skeleton motion as BVH (export for animation tools, e.g. Blender's importer).
//
// A motion is a hierarchy (joint names, parents before children, rest offsets
// in metres in the parent's frame, which at rest has the world's axes) and
// per frame the root's world position (metres) and every joint's LOCAL
// rotation (joint frame relative to its parent's; the rest pose is the
// identity; the root's is relative to the world). This is what the skeleton
// stream (proto/stagecap.proto) carries and what Skeleton::ForwardKinematics
// produces, so the same writer serves `stagecap sub --bvh` and
// `stagecap export-bvh`.
//
// BVH written: root channels Xposition Yposition Zposition Zrotation
// Xrotation Yrotation, other joints Zrotation Xrotation Yrotation (degrees,
// R = Rz Rx Ry), leaves get an End Site. Units: units_per_m (100 = cm). With
// y_up the world (z up) is turned to the BVH convention (y up, z towards the
// viewer): (x, y, z)_bvh = (x, z, -y)_world; rotations are conjugated alike,
// so BvhClip::ForwardKinematics of the result gives the same joint positions
// in that frame.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "body/bvh.h"
#include "body/skeleton.h"

namespace stagecap {

struct MotionHierarchy {
  std::vector<std::string> names;
  std::vector<int> parents;                     // -1 for the root (index 0)
  std::vector<Eigen::Vector3d> rest_offsets_m;  // from the parent, parent frame
  int num_joints() const { return static_cast<int>(names.size()); }
};

struct MotionFrame {
  Eigen::Vector3d root_position_m = Eigen::Vector3d::Zero();  // world
  std::vector<Eigen::Quaterniond> local_rotations;            // per joint, unit
};

struct BvhExportOptions {
  double units_per_m = 100;  // > 0; 100 writes centimetres
  bool y_up = true;          // convert the z-up world to BVH's y-up convention
  double end_site_m = 0.05;  // > 0: length of the End Site of a leaf joint
  bool Check() const;
};

MotionHierarchy HierarchyFromSkeleton(const Skeleton& skeleton);
MotionFrame MotionFrameFromDofs(const Skeleton& skeleton, const Eigen::VectorXd& dofs);
MotionFrame MotionFrameFromState(const Skeleton& skeleton, const SkeletonState& state);

// Throws std::invalid_argument when the hierarchy is malformed (a parent not
// before its child, sizes that disagree) or a frame has the wrong joint count.
BvhClip MotionToBvh(const MotionHierarchy& hierarchy, const std::vector<MotionFrame>& frames,
                    double frame_time_s, const BvhExportOptions& options = {});

}  // namespace stagecap
