#include "pipeline/stream_codec.h"

#include <cmath>

#include <stdexcept>

#include <fmt/format.h>

#include "core/version.h"

namespace stagecap {

namespace pb = stream::v1;

namespace {

void SetVec(const Eigen::Vector3d& v, pb::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Eigen::Vector3d GetVec(const pb::Vec3& v) { return {v.x(), v.y(), v.z()}; }

pb::ViewStatus ToProto(ViewStatus s) {
  switch (s) {
    case ViewStatus::kPresent:
      return pb::VIEW_STATUS_PRESENT;
    case ViewStatus::kMissing:
      return pb::VIEW_STATUS_MISSING;
    case ViewStatus::kLost:
      return pb::VIEW_STATUS_LOST;
  }
  return pb::VIEW_STATUS_UNSPECIFIED;
}

pb::ActorVisibility ToProto(ActorVisibility v) {
  switch (v) {
    case ActorVisibility::kNoImage:
      return pb::ACTOR_NO_IMAGE;
    case ActorVisibility::kOutOfView:
      return pb::ACTOR_OUT_OF_VIEW;
    case ActorVisibility::kClipped:
      return pb::ACTOR_CLIPPED;

    case ActorVisibility::kInView:
      return pb::ACTOR_IN_VIEW;
  }
  return pb::ACTOR_VISIBILITY_UNSPECIFIED;
}

}  // namespace

pb::StreamHeader MakeStreamHeader(const Skeleton& skeleton, const StreamDescription& d) {
  pb::StreamHeader h;
  h.set_protocol_version(kStreamProtocolVersion);
  h.set_actor(d.actor);
  h.set_units("m");
  h.set_coordinate_frame("world: right-handed, z up (calibration.toml)");
  const MotionHierarchy hier = HierarchyFromSkeleton(skeleton);
  for (int j = 0; j < hier.num_joints(); ++j) {
    pb::JointInfo* ji = h.add_joints();
    ji->set_name(hier.names[j]);
    ji->set_parent(hier.parents[j]);
    SetVec(hier.rest_offsets_m[j], ji->mutable_rest_offset());
  }
  for (int k = 0; k < kNumCanonicalJoints; ++k)
    h.add_canonical_joints(std::string(JointName(static_cast<CanonicalJoint>(k))));
  for (const std::string& c : d.cameras) h.add_cameras(c);
  h.set_nominal_fps(d.nominal_fps);
  h.set_method(d.method);
  h.set_stagecap_version(kVersion);
  h.set_stream_start_host_ns(d.stream_start_host_ns);
  h.set_source(d.source);
  return h;
}

pb::SkeletonFrame MakeSkeletonFrame(const Skeleton& skeleton, const PipelineOutput& out) {
  pb::SkeletonFrame f;
  f.set_protocol_version(kStreamProtocolVersion);
  f.set_frame(out.frame);
  f.set_sequence(out.sequence);
  f.set_timestamp_ns(out.timestamp_ns);
  f.set_capture_host_ns(out.capture_host_ns);
  switch (out.state) {
    case TrackState::kSearching:
      f.set_state(pb::TRACKING_STATE_SEARCHING);
      break;
    case TrackState::kInitialised:
      f.set_state(pb::TRACKING_STATE_INITIALISED);
      break;
    case TrackState::kTracking:
      f.set_state(pb::TRACKING_STATE_TRACKING);
      break;
  }
  if (out.dofs) {
    const SkeletonState s = skeleton.ForwardKinematics(*out.dofs);
    const MotionFrame m = MotionFrameFromState(skeleton, s);
    // Per skeleton joint: its canonical joint's confidence, or its nearest
    // canonical ancestor's.
    std::vector<int> canonical_of(skeleton.num_joints(), -1);
    for (int k = 0; k < kNumCanonicalJoints; ++k)
      canonical_of[skeleton.CanonicalIndex(static_cast<CanonicalJoint>(k))] = k;
    for (int j = 0; j < skeleton.num_joints(); ++j) {
      int a = j;
      while (a >= 0 && canonical_of[a] < 0) a = skeleton.joint(a).parent;
      const double confidence = a >= 0 ? out.confidence[canonical_of[a]] : 0.0;
      pb::JointSample* js = f.add_joints();
      js->set_confidence(static_cast<float>(confidence));
      SetVec(s.world_p[j], js->mutable_position());
      const Eigen::Quaterniond& q = m.local_rotations[j];
      js->mutable_local_rotation()->set_w(q.w());
      js->mutable_local_rotation()->set_x(q.x());
      js->mutable_local_rotation()->set_y(q.y());
      js->mutable_local_rotation()->set_z(q.z());
    }
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      SetVec(out.canonical[k], f.add_canonical());
      f.add_canonical_confidence(static_cast<float>(out.confidence[k]));
    }
  }
  for (const PipelineViewOutput& v : out.views) {
    pb::ViewState* vs = f.add_views();
    vs->set_status(ToProto(v.status));
    vs->set_w_s(static_cast<float>(v.w_s));
    vs->set_w_d(static_cast<float>(v.w_d));
    vs->set_reliability(static_cast<float>(v.reliability));
    vs->set_prior_iou(static_cast<float>(v.prior_iou));
    vs->set_area_change(static_cast<float>(v.area_change));
    vs->set_detected_joints(v.detected_joints);
    vs->set_actor(ToProto(v.actor));
    vs->set_detection_age(v.detection_age);
  }
  pb::StageTimes* t = f.mutable_times();
  t->set_detection_ms(static_cast<float>(out.detection_ms));
  t->set_segmentation_ms(static_cast<float>(out.segmentation_ms));
  t->set_image_sog_ms(static_cast<float>(out.image_sog_ms));
  t->set_optimisation_ms(static_cast<float>(out.optimisation_ms));
  t->set_tracker_ms(static_cast<float>(out.tracker_ms));
  return f;
}

void CheckStreamSkeleton(const pb::StreamHeader& header) {
  for (int j = 0; j < header.joints_size(); ++j) {
    const pb::JointInfo& joint = header.joints(j);
    const int parent = joint.parent();
    if (j == 0 ? parent != -1 : (parent < 0 || parent >= j)) {
      throw std::invalid_argument(fmt::format(
          "stream header: joint {} ('{}') has parent {}; parents must come before their children "
          "and only joint 0 is the root",
          j, joint.name(), parent));
    }
    const auto& o = joint.rest_offset();
    if (!std::isfinite(o.x()) || !std::isfinite(o.y()) || !std::isfinite(o.z()))
      throw std::invalid_argument(
          fmt::format("stream header: joint {} ('{}') has a non-finite rest offset", j, joint.name()));
  }
}

MotionHierarchy HierarchyFromHeader(const pb::StreamHeader& header) {
  CheckStreamSkeleton(header);
  MotionHierarchy h;
  for (const pb::JointInfo& j : header.joints()) {
    h.names.push_back(j.name());
    h.parents.push_back(j.parent());
    h.rest_offsets_m.push_back(GetVec(j.rest_offset()));
  }
  return h;
}

MotionFrame MotionFrameFromMessage(const pb::StreamHeader& header, const pb::SkeletonFrame& frame) {
  if (frame.joints_size() != header.joints_size())
    throw std::invalid_argument(fmt::format("frame {}: {} joints, the header has {}", frame.frame(),
                                            frame.joints_size(), header.joints_size()));
  MotionFrame m;
  if (frame.joints_size() > 0) m.root_position_m = GetVec(frame.joints(0).position());
  for (const pb::JointSample& j : frame.joints()) {
    const auto& q = j.local_rotation();
    m.local_rotations.push_back(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized());
  }
  return m;
}

PoseFrame PoseFrameFromMessage(const pb::StreamHeader& header, const pb::SkeletonFrame& frame) {
  PoseFrame p;
  p.frame = frame.frame();
  p.timestamp_ns = frame.timestamp_ns();
  if (frame.canonical_size() == 0) return p;
  if (frame.canonical_size() != header.canonical_joints_size())
    throw std::invalid_argument(fmt::format("frame {}: {} canonical joints, the header has {}",
                                            frame.frame(), frame.canonical_size(),
                                            header.canonical_joints_size()));
  for (int k = 0; k < frame.canonical_size(); ++k)
    p.joints[header.canonical_joints(k)] = GetVec(frame.canonical(k));
  return p;
}

const char* TrackingStateName(pb::TrackingState s) {
  switch (s) {
    case pb::TRACKING_STATE_SEARCHING:
      return "searching";
    case pb::TRACKING_STATE_INITIALISED:
      return "initialised";
    case pb::TRACKING_STATE_TRACKING:
      return "tracking";
    default:
      return "unspecified";
  }
}

}  // namespace stagecap
