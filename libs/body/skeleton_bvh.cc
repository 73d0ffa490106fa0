#include "body/skeleton_bvh.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "core/check.h"

namespace stagecap {

bool BvhExportOptions::Check() const { return units_per_m > 0 && end_site_m > 0; }

MotionHierarchy HierarchyFromSkeleton(const Skeleton& skeleton) {
  MotionHierarchy h;
  for (const Joint& j : skeleton.joints()) {
    h.names.push_back(j.name);
    h.parents.push_back(j.parent);
    h.rest_offsets_m.push_back(j.parent < 0 ? Eigen::Vector3d::Zero() : j.offset_m);
  }
  return h;
}

MotionFrame MotionFrameFromDofs(const Skeleton& skeleton, const Eigen::VectorXd& dofs) {
  return MotionFrameFromState(skeleton, skeleton.ForwardKinematics(dofs));
}

MotionFrame MotionFrameFromState(const Skeleton& skeleton, const SkeletonState& s) {
  MotionFrame f;
  f.root_position_m = s.world_p[0];
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const int p = skeleton.joint(j).parent;
    const Eigen::Matrix3d local = p < 0 ? s.world_R[j] : s.world_R[p].transpose() * s.world_R[j];
    f.local_rotations.push_back(Eigen::Quaterniond(local).normalized());
  }
  return f;
}

BvhClip MotionToBvh(const MotionHierarchy& h, const std::vector<MotionFrame>& frames,
                    double frame_time_s, const BvhExportOptions& options) {
  STAGECAP_CHECK(options.Check());
  const int n = h.num_joints();
  if (n == 0 || static_cast<int>(h.parents.size()) != n ||
      static_cast<int>(h.rest_offsets_m.size()) != n)
    throw std::invalid_argument("BVH export: hierarchy sizes disagree (names, parents, offsets)");
  if (h.parents[0] != -1) throw std::invalid_argument("BVH export: joint 0 must be the root");
  for (int j = 1; j < n; ++j) {
    if (h.parents[j] < 0 || h.parents[j] >= j)
      throw std::invalid_argument(
          fmt::format("BVH export: joint '{}' has parent {} (parents must come first)", h.names[j],
                      h.parents[j]));
  }
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();  // bvh from world
  if (options.y_up) A << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const double s = options.units_per_m;

  BvhClip clip;
  clip.frame_time_s = frame_time_s;
  std::vector<int> bvh_index(n, -1);
  std::vector<bool> has_child(n, false);
  for (int j = 1; j < n; ++j) has_child[h.parents[j]] = true;
  int channel = 0;
  const std::vector<BvhChannel> rot = {BvhChannel::kZrotation, BvhChannel::kXrotation,
                                       BvhChannel::kYrotation};
  for (int j = 0; j < n; ++j) {
    BvhJoint b;
    b.name = h.names[j];
    b.parent = j == 0 ? -1 : bvh_index[h.parents[j]];
    b.offset = s * (A * h.rest_offsets_m[j]);
    if (j == 0)
      b.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    b.channels.insert(b.channels.end(), rot.begin(), rot.end());
    b.first_channel = channel;
    channel += static_cast<int>(b.channels.size());
    bvh_index[j] = static_cast<int>(clip.joints.size());
    clip.joints.push_back(b);
    if (!has_child[j]) {
      // End Site along the bone into this joint (or up for a lone root).
      Eigen::Vector3d dir = h.rest_offsets_m[j];
      if (dir.norm() < 1e-9) dir = Eigen::Vector3d::UnitZ();
      BvhJoint e;
      e.name = h.names[j] + "_end";
      e.parent = bvh_index[j];
      e.offset = s * options.end_site_m * (A * dir.normalized());
      e.end_site = true;
      e.first_channel = channel;
      clip.joints.push_back(e);
    }
  }
  clip.num_channels = channel;
  clip.frames.resize(static_cast<Eigen::Index>(frames.size()), channel);
  for (size_t f = 0; f < frames.size(); ++f) {
    const MotionFrame& m = frames[f];
    if (static_cast<int>(m.local_rotations.size()) != n)
      throw std::invalid_argument(fmt::format("BVH export: frame {} has {} rotations, {} joints", f,
                                              m.local_rotations.size(), n));
    const Eigen::Vector3d root = s * (A * m.root_position_m);
    for (int k = 0; k < 3; ++k) clip.frames(f, k) = root(k);
    for (int j = 0; j < n; ++j) {
      const Eigen::Matrix3d R =
          A * m.local_rotations[j].normalized().toRotationMatrix() * A.transpose();
      // R = Rz(a) Rx(b) Ry(c): Eigen's eulerAngles(2, 0, 1) returns (a, b, c).
      const Eigen::Vector3d zxy = R.eulerAngles(2, 0, 1);
      const int c0 = clip.joints[bvh_index[j]].first_channel + (j == 0 ? 3 : 0);
      for (int k = 0; k < 3; ++k) clip.frames(f, c0 + k) = zxy(k) * 180.0 / M_PI;
    }
  }
  return clip;
}

}  // namespace stagecap
