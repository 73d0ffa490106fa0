#pragma once
// Skeleton: the articulated kinematic model of the actor.
//
// A tree of joints (parents before children). Every joint frame is aligned
// with the world at rest: x = actor's right, y = forward, z = up; metres. The
// pose is a vector of DOFs (radians for rotations, metres for the root
// translation): the root carries tx, ty, tz and rotations; other joints carry
// 0-3 elementary rotations about their own axes, applied in order
// (R_local = R_dof1 R_dof2 R_dof3). Each DOF has limits.
//
// Forward kinematics (FK):
//   R_world[j] = R_world[parent] R_local[j]
//   p_world[j] = p_world[parent] + R_world[parent] offset[j]
// A point attached to joint j with local coordinates q (in joint j's frame,
// relative to the joint) is at p_world[j] + R_world[j] q. Its Jacobian
// w.r.t. DOF k is axis_k x (p - pivot_k) for rotations and axis_k for
// translations, non-zero only for DOFs on the joint's chain to the root.
//
// The default skeleton (26 joints, 49 DOFs, the 19 canonical joints of
// SPEC.md among them) is config/actor/skeleton.yaml, compiled in.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/joints.h"

namespace stagecap {

enum class DofType { kTx, kTy, kTz, kRotation };

struct Dof {
  DofType type = DofType::kRotation;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit, joint frame (rotations) or world (tx..)
  double min = 0, max = 0;                          // radians or metres
  int joint = -1;
  std::string name;  // "l_elbow.-rz"
};

struct Joint {
  std::string name;
  int parent = -1;                                     // -1 for the root
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // from the parent at rest
  std::vector<int> dofs;                               // indices into Skeleton::dofs()
};

// FK result for one pose. Filled by Skeleton::ForwardKinematics.
struct SkeletonState {
  std::vector<Eigen::Matrix3d> world_R;    // per joint, world from joint
  std::vector<Eigen::Vector3d> world_p;    // per joint, metres
  std::vector<Eigen::Vector3d> dof_axis;   // per DOF, world axis of its motion
  std::vector<Eigen::Vector3d> dof_pivot;  // per DOF, world point it rotates about
};

class Skeleton {
 public:
  // Parses the YAML layout of config/actor/skeleton.yaml. Throws
  // std::runtime_error naming `source` and the joint/field.
  static Skeleton FromYaml(const std::string& yaml_text, const std::string& source);
  static const Skeleton& Default();
  std::string ToYaml() const;

  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_dofs() const { return static_cast<int>(dofs_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  const std::vector<Dof>& dofs() const { return dofs_; }
  const Joint& joint(int j) const { return joints_[j]; }
  // Index of a joint by name, -1 if absent.
  int JointIndex(const std::string& name) const;
  // Index of each canonical joint (all present by construction).
  int CanonicalIndex(CanonicalJoint j) const { return canonical_[static_cast<int>(j)]; }
  // Children of a joint.
  const std::vector<int>& Children(int j) const { return children_[j]; }
  // DOFs on the chain from the root to `j` (inclusive), root first.
  const std::vector<int>& ChainDofs(int j) const { return chain_dofs_[j]; }
  // True when `ancestor` is `j` or one of its ancestors.
  bool IsAncestor(int ancestor, int j) const;

  // Changes the rest offsets (bone lengths/directions), e.g. per actor.
  void SetOffset(int j, const Eigen::Vector3d& offset_m) { joints_[j].offset_m = offset_m; }
  // Uniformly scales all offsets.
  void Scale(double factor);

  Eigen::VectorXd RestPose() const { return Eigen::VectorXd::Zero(num_dofs()); }
  Eigen::VectorXd ClampToLimits(const Eigen::VectorXd& dofs) const;
  // The local rotation of joint j for the given DOFs.
  Eigen::Matrix3d LocalRotation(int j, const Eigen::VectorXd& dofs) const;

  void ForwardKinematics(const Eigen::VectorXd& dofs, SkeletonState* state) const;
  SkeletonState ForwardKinematics(const Eigen::VectorXd& dofs) const {
    SkeletonState s;
    ForwardKinematics(dofs, &s);
    return s;
  }
  // World positions of the 19 canonical joints.
  std::array<Eigen::Vector3d, kNumCanonicalJoints> CanonicalPositions(const SkeletonState& s) const;

  // 3 x num_dofs Jacobian of the world point p_world, rigidly attached to
  // joint j, w.r.t. all DOFs (zero outside ChainDofs(j)).
  void PointJacobian(const SkeletonState& state, int j, const Eigen::Vector3d& p_world,
                     Eigen::Matrix<double, 3, Eigen::Dynamic>* J) const;

 private:
  void Finalize(const std::string& source);

  std::vector<Joint> joints_;
  std::vector<Dof> dofs_;
  std::vector<std::vector<int>> children_;
  std::vector<std::vector<int>> chain_dofs_;
  std::array<int, kNumCanonicalJoints> canonical_{};
};

// Rotation matrix of `angle` radians about a unit axis.
Eigen::Matrix3d AxisAngle(const Eigen::Vector3d& axis, double angle);

}  // namespace stagecap
