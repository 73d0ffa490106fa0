#include "pipeline/vmc.h"

#include <stdexcept>

#include <fmt/format.h>

#include "pipeline/stream_codec.h"

namespace stagecap {

namespace pb = stream::v1;

namespace {

Eigen::Matrix3d Swap() {
  Eigen::Matrix3d s;
  s << 1, 0, 0, 0, 0, 1, 0, 1, 0;
  return s;
}

struct BoneSpec {
  const char* bone;
  const char* joint;   // "" for UpperChest
  const char* parent;  // Unity parent bone, "" for Hips
};

// Parents before children.
constexpr BoneSpec kBones[] = {
    {"Hips", "pelvis", ""},
    {"Spine", "spine", "Hips"},
    {"Chest", "chest", "Spine"},
    {"UpperChest", "", "Chest"},
    {"Neck", "neck", "UpperChest"},
    {"Head", "head", "Neck"},
    {"LeftShoulder", "l_clavicle", "UpperChest"},
    {"LeftUpperArm", "l_shoulder", "LeftShoulder"},
    {"LeftLowerArm", "l_elbow", "LeftUpperArm"},
    {"LeftHand", "l_wrist", "LeftLowerArm"},
    {"RightShoulder", "r_clavicle", "UpperChest"},
    {"RightUpperArm", "r_shoulder", "RightShoulder"},
    {"RightLowerArm", "r_elbow", "RightUpperArm"},
    {"RightHand", "r_wrist", "RightLowerArm"},
    {"LeftUpperLeg", "l_hip", "Hips"},
    {"LeftLowerLeg", "l_knee", "LeftUpperLeg"},
    {"LeftFoot", "l_ankle", "LeftLowerLeg"},
    {"LeftToes", "l_toe", "LeftFoot"},
    {"RightUpperLeg", "r_hip", "Hips"},
    {"RightLowerLeg", "r_knee", "RightUpperLeg"},
    {"RightFoot", "r_ankle", "RightLowerLeg"},
    {"RightToes", "r_toe", "RightFoot"},
};

Eigen::Vector3d Vec(const pb::Vec3& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

Eigen::Vector3d UnityFromWorld(const Eigen::Vector3d& v_world) {
  return {v_world.x(), v_world.z(), v_world.y()};
}

Eigen::Matrix3d UnityFromWorld(const Eigen::Matrix3d& R_world) {
  const Eigen::Matrix3d s = Swap();
  return s * R_world * s;
}

VmcMapping::VmcMapping(const pb::StreamHeader& header) {
  CheckStreamSkeleton(header);
  num_stream_joints_ = header.joints_size();
  auto find = [&](const std::string& name) {
    for (int j = 0; j < header.joints_size(); ++j)
      if (header.joints(j).name() == name) return j;
    throw std::invalid_argument(fmt::format(
        "VMC: the stream's skeleton (actor '{}') has no joint '{}' to drive a Unity bone",
        header.actor(), name));
  };
  for (int j = 0; j < header.joints_size(); ++j) stream_parents_.push_back(header.joints(j).parent());
  chest_ = find("chest");
  const int neck = find("neck");
  upper_chest_offset_m_ = 0.5 * Vec(header.joints(neck).rest_offset());
  // Rest positions of the stream joints (world, at rest every frame is
  // aligned with the world, so offsets add up).
  std::vector<Eigen::Vector3d> rest_world(header.joints_size());
  for (int j = 0; j < header.joints_size(); ++j) {
    const int p = header.joints(j).parent();
    rest_world[j] = (p >= 0 ? rest_world[p] : Eigen::Vector3d::Zero()) +
                    Vec(header.joints(j).rest_offset());
  }
  std::vector<Eigen::Vector3d> bone_rest_world;
  for (const BoneSpec& b : kBones) {
    names_.push_back(b.bone);
    int parent = -1;
    for (size_t k = 0; k < names_.size(); ++k)
      if (names_[k] == b.parent) parent = static_cast<int>(k);
    parents_.push_back(parent);
    const int j = *b.joint ? find(b.joint) : -1;
    joint_.push_back(j);
    bone_rest_world.push_back(j >= 0 ? rest_world[j] : rest_world[chest_] + upper_chest_offset_m_);
    rest_.push_back(UnityFromWorld(parent >= 0 ? bone_rest_world.back() - bone_rest_world[parent]
                                               : bone_rest_world.back()));
  }
}

VmcFrame VmcMapping::Map(const pb::SkeletonFrame& frame) const {
  VmcFrame out;
  out.time_s = frame.timestamp_ns() * 1e-9;
  if (frame.joints_size() == 0) return out;  // searching
  if (frame.joints_size() != num_stream_joints_)
    throw std::invalid_argument(fmt::format("VMC: frame {} has {} joints, its header {}",
                                            frame.frame(), frame.joints_size(),
                                            num_stream_joints_));
  out.tracking = true;
  // World rotations of the stream joints from their local ones.
  std::vector<Eigen::Matrix3d> R_world(num_stream_joints_);
  for (int j = 0; j < num_stream_joints_; ++j) {
    const pb::Quaternion& q = frame.joints(j).local_rotation();
    const Eigen::Matrix3d local = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized()
                                      .toRotationMatrix();
    const int p = stream_parents_[j];
    R_world[j] = p >= 0 ? R_world[p] * local : local;
  }
  std::vector<Eigen::Matrix3d> bone_R(names_.size());
  std::vector<Eigen::Vector3d> bone_p(names_.size());
  for (size_t b = 0; b < names_.size(); ++b) {
    const int j = joint_[b];
    if (j >= 0) {
      bone_R[b] = R_world[j];
      bone_p[b] = Vec(frame.joints(j).position());
    } else {
      bone_R[b] = R_world[chest_];
      bone_p[b] = Vec(frame.joints(chest_).position()) + R_world[chest_] * upper_chest_offset_m_;
    }
    VmcBone bone;
    bone.name = names_[b];
    const int p = parents_[b];
    const Eigen::Matrix3d local = p >= 0 ? Eigen::Matrix3d(bone_R[p].transpose() * bone_R[b])
                                         : bone_R[b];
    const Eigen::Vector3d pos = p >= 0 ? Eigen::Vector3d(bone_R[p].transpose() * (bone_p[b] - bone_p[p]))
                                       : bone_p[b];
    bone.rotation = Eigen::Quaterniond(UnityFromWorld(local)).normalized();
    bone.position = UnityFromWorld(pos);
    out.bones.push_back(std::move(bone));
  }
  return out;
}

}  // namespace stagecap
