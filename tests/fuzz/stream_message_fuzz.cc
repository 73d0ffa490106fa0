// Fuzz harness: the skeleton stream as its subscribers decode it
// (pipeline/stream_codec.h, what `stagecap sub --jsonl --bvh` and
// `stagecap vmc` do with each message). Input: a 2-byte little-endian length,
// that many bytes of a StreamMessage (the header), then a StreamMessage (the
// frame).
#include <cstdlib>

#include <google/protobuf/stubs/logging.h>

#include "body/bvh.h"
#include "fuzz_support.h"
#include "pipeline/stream_codec.h"
#include "pipeline/vmc.h"

using namespace stagecap;
namespace pb = stagecap::stream::v1;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // protobuf logs every string field with invalid UTF-8 it refuses: noise here.
  static const bool quiet = [] {
    google::protobuf::SetLogHandler(nullptr);
    return true;
  }();
  (void)quiet;
  if (size < 2) return 0;
  const std::size_t first = std::min<std::size_t>(size - 2, data[0] | (data[1] << 8));
  pb::StreamMessage header_message, frame_message;
  if (!header_message.ParseFromArray(data + 2, static_cast<int>(first))) return 0;
  if (!frame_message.ParseFromArray(data + 2 + first, static_cast<int>(size - 2 - first)))
    return 0;
  if (!header_message.has_header() || !frame_message.has_frame()) return 0;
  const pb::StreamHeader& header = header_message.header();
  const pb::SkeletonFrame& frame = frame_message.frame();
  try {
    (void)PoseFrameFromMessage(header, frame);
  } catch (const std::invalid_argument&) {
  }
  try {
    const MotionFrame motion = MotionFrameFromMessage(header, frame);
    (void)FormatBvh(MotionToBvh(HierarchyFromHeader(header), {motion}, 1.0 / 30));
  } catch (const std::invalid_argument&) {
  }
  try {
    const VmcMapping mapping(header);
    (void)mapping.Map(frame);
  } catch (const std::invalid_argument&) {
  }
  (void)TrackingStateName(frame.state());
  return 0;
}
