#pragma once
// BVH motion files: import (any channel order, any joint names), forward
// kinematics in the file's own frame and units, and export.
//
// Conventions of the format: a joint's OFFSET is its rest position relative
// to its parent, in file units; its local transform in a frame is
// T(t) * R(rotation channels in the listed order, each about the joint's own
// x/y/z axis, degrees), where t is the offset with each axis that has a
// position channel replaced by that channel's value (absolute position
// channels, as Blender reads them; for a root at OFFSET 0 the same as adding). "End Site" blocks become
// joints without channels named "<parent>_end". Frame values are stored as
// read (degrees, file units).

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace stagecap {

class BvhError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // file units
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // column of the first channel in a frame row
  bool end_site = false;
};

struct BvhClip {
  std::vector<BvhJoint> joints;  // parents before children
  int num_channels = 0;
  double frame_time_s = 0;
  Eigen::MatrixXd frames;  // num_frames x num_channels

  int num_frames() const { return static_cast<int>(frames.rows()); }
  int JointIndex(const std::string& name) const;  // -1 if absent
  // Global rotations and positions of every joint in `frame` (file frame and
  // units); frame = -1 gives the rest pose (all channels zero).
  void ForwardKinematics(int frame, std::vector<Eigen::Matrix3d>* world_R,
                         std::vector<Eigen::Vector3d>* world_p) const;
};

// Throws BvhError naming the file and line (missing MOTION, wrong channel
// count, malformed numbers, truncated frames ...).
BvhClip ParseBvh(const std::string& text, const std::string& source);
BvhClip ReadBvh(const std::filesystem::path& path);

std::string FormatBvh(const BvhClip& clip);
void WriteBvh(const BvhClip& clip, const std::filesystem::path& path);

// Rotation of one channel ordering (e.g. Z, X, Y) from degrees.
Eigen::Matrix3d BvhRotation(const std::vector<BvhChannel>& channels, const double* values_deg);

}  // namespace stagecap
