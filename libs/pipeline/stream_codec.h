#pragma once
// Conversions between the pipeline's results and the skeleton stream's
// protobuf messages (proto/stagecap.proto, package stagecap.stream.v1), and
// from the stream back to stagecap's own formats (pose JSONL, BVH motion).
//
// Frames and units as in the .proto: world frame of the calibration (z up),
// metres, local rotations relative to the parent joint, nanoseconds.

#include <string>
#include <vector>

#include "body/actor.h"
#include "body/skeleton_bvh.h"
#include "io/pose_jsonl.h"
#include "pipeline/pipeline.h"
#include "stagecap.pb.h"

namespace stagecap {

inline constexpr std::uint32_t kStreamProtocolVersion = 1;

struct StreamDescription {
  std::string actor = "actor";  // the topic
  std::vector<std::string> cameras;
  double nominal_fps = 30;
  std::string method = "full";
  std::string source;  // "replay:<dir>" | "live:<studio>"
  TimestampNs stream_start_host_ns = 0;
};

stream::v1::StreamHeader MakeStreamHeader(const Skeleton& skeleton, const StreamDescription& d);

// The message of one pipeline output (publish_host_ns, latency_ms and
// dropped_framesets are filled by the publisher).
stream::v1::SkeletonFrame MakeSkeletonFrame(const Skeleton& skeleton, const PipelineOutput& out);

// A header's skeleton as a receiver can use it: every joint's parent before
// it (joint 0 the root, parent -1), finite rest offsets. Throws
// std::invalid_argument naming the joint otherwise (a malformed or hostile
// message must not index out of the joint list).
void CheckStreamSkeleton(const stream::v1::StreamHeader& header);

// Decoding (stagecap sub, tests). Throw std::invalid_argument when the frame
// does not match the header (joint counts) or the header's skeleton is
// malformed (CheckStreamSkeleton).
MotionHierarchy HierarchyFromHeader(const stream::v1::StreamHeader& header);
MotionFrame MotionFrameFromMessage(const stream::v1::StreamHeader& header,
                                   const stream::v1::SkeletonFrame& frame);
// The SPEC.md pose-file line of a frame: canonical joints by name; a
// searching frame has no joints.
PoseFrame PoseFrameFromMessage(const stream::v1::StreamHeader& header,
                               const stream::v1::SkeletonFrame& frame);

const char* TrackingStateName(stream::v1::TrackingState s);

}  // namespace stagecap
