#pragma once
// The link between capture nodes and the fusion node (proto/
// stagecap_node.proto, docs/service.md "Scale-out"), over ZeroMQ: the fusion
// node binds a ROUTER (FusionLink), each capture node connects a DEALER whose
// routing id is its name (CaptureLink). Each side's socket belongs to one
// thread of its link; the other threads hand it messages through a queue.
//
// FusionLink (the fusion node): accepts the capture nodes the studio config
// lists (a Hello of another protocol version, from an unknown node, or
// claiming a camera the config gives another node is refused and logged),
// answers their clock requests, stores each ViewFrame's detections and hands
// the frame to the camera's handler (RemoteCamera), and asks each round's
// segmentation from the nodes that hold the frameset's views, waiting at
// most segment_timeout_ms (views not answered in time have no image this
// round, counted). A message for an unknown camera, from a node for a camera
// it does not own, or whose time is off the fusion clock by more than
// kMaxClockErrorMs (the node's clock jumped) is dropped with a log line
// naming the node. A node that sends nothing for node_timeout_s is lost.
//
// CaptureLink (a capture node): Hello every second (and at once after the
// fusion node restarts), a ClockRequest every 250 ms (ClockOffsetEstimator),
// ViewFrames and ViewSegments out; SegmentRequests in, handed to a callback
// on the link's worker thread (one at a time; only the newest waiting one:
// the fusion node has one round outstanding), TrackedPoses to a callback on
// the link's thread.
//
// Clocks: CLOCK_MONOTONIC on each host (an injectable Clock for tests).

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "acquisition/frame.h"
#include "core/joints.h"
#include "core/time.h"
#include "pipeline/service_config.h"
#include "tracking/energy.h"
#include "tracking/view_segmentation.h"

namespace stagecap {

inline constexpr std::uint32_t kNodeProtocolVersion = 1;
// A ViewFrame whose arrival on the fusion clock is later than its receipt
// by more than this, or earlier by more than kMaxFrameAgeMs, is dropped.
inline constexpr double kMaxClockErrorMs = 50;
inline constexpr double kMaxFrameAgeMs = 5000;
// A larger message drops its sender's connection (ZMQ_MAXMSGSIZE): the
// largest real one, a 4K view's labels, is far below.
inline constexpr std::int64_t kMaxMessageBytes = 16 << 20;

// Fusion clock minus node clock from request/response samples (NTP): the
// offset of the least-delay sample of the last `window` (delay only adds, so
// the least-delayed sample's offset is the most exact; the window follows
// drift). A sample whose offset is further from the estimate than jump_ns
// while its own error bound (delay / 2) is below jump_ns means the clock
// jumped: the estimate restarts from it.
class ClockOffsetEstimator {
 public:
  explicit ClockOffsetEstimator(int window = 32, TimestampNs jump_ns = 20'000'000);
  // t0: request sent (node), t1: received (fusion), t2: reply sent (fusion),
  // t3: reply received (node). Returns true when the sample restarted the
  // estimate (a jump; not for the first sample).
  bool AddSample(TimestampNs t0, TimestampNs t1, TimestampNs t2, TimestampNs t3);
  bool valid() const { return !samples_.empty(); }
  TimestampNs offset_ns() const;  // 0 before the first sample
  TimestampNs delay_ns() const;   // of the sample the offset comes from
  int jumps() const { return jumps_; }

 private:
  struct Sample {
    TimestampNs offset, delay;
  };
  int window_;
  TimestampNs jump_ns_;
  std::vector<Sample> samples_;  // oldest first, at most window_
  int jumps_ = 0;
};

// One camera frame as the fusion node receives it.
struct RemoteViewFrame {
  int camera = -1;                           // studio camera index
  FrameMetadata meta;                        // host_timestamp_ns on the fusion clock
  std::optional<ViewDetections> detections;  // none: no detector ran
  int detection_age = -1;
  std::int64_t session_frame = -1;
  size_t message_bytes = 0;
};

struct NodeLinkStatus {
  std::string name;
  std::vector<std::string> cameras;
  bool connected = false;   // accepted and heard from within node_timeout_s
  double last_seen_s = -1;  // seconds since its last message; -1: never
  bool replay_finished = false;
  TimestampNs clock_offset_ns = 0;  // fusion minus node, as the node reports it
  bool clock_synchronised = false;
  std::int64_t frames = 0, frame_bytes = 0;      // ViewFrames accepted, their bytes
  std::int64_t segments = 0, segment_bytes = 0;  // ViewSegments accepted in time, their bytes
  std::int64_t bytes_to_node = 0;                // what the fusion node sent it (requests, poses)
  std::int64_t segments_late = 0;                // ViewSegments after their round gave up
  std::int64_t segments_missing = 0;             // views a round went on without
  std::int64_t dropped = 0;                      // messages refused (logged)
  std::int64_t rejoins = 0;                      // accepted again after being lost
  nlohmann::json ToJson() const;
};

class FusionLink {
 public:
  using Clock = std::function<TimestampNs()>;
  using FrameHandler = std::function<void(const RemoteViewFrame&)>;
  // cameras: the studio's camera names, by index. replay_epoch: offer the
  // nodes a common start for a replay paced at its recorded rate (1 s after
  // the first node is accepted; HelloReply.replay_epoch_ns). Throws
  // std::runtime_error naming the endpoint when it cannot bind.
  FusionLink(const NodesConfig& nodes, std::vector<std::string> cameras, bool replay_epoch = false,
             Clock clock = {});
  ~FusionLink();
  FusionLink(const FusionLink&) = delete;
  FusionLink& operator=(const FusionLink&) = delete;

  std::string bound_endpoint() const;
  // The handler of camera `camera`'s frames (RemoteCamera while streaming;
  // none: its frames are dropped), called on the link's thread.
  void SetFrameHandler(int camera, FrameHandler handler);
  // Until this is called every frame waits (at most 64 per camera); then
  // the waiting ones go to their handlers in arrival order (on the caller's
  // thread) and later ones as they come. Called once the fusion node's
  // cameras have all started, so that their first frames land together.
  void StartDelivery();
  // Whether the node hosting `camera` is connected; whether frames of it
  // arrived within the last `within_s` too; the node's name.
  bool Connected(int camera) const;
  bool Streaming(int camera, double within_s) const;
  TimestampNs Now() const;  // the link's clock
  // When the last frame of `camera` arrived (link clock), -1: never.
  TimestampNs LastFrameNs(int camera) const;
  const std::string& OwnerOf(int camera) const;
  // The detections that came with camera's frame `frame_id` (nullopt: none,
  // or forgotten: the last 64 frames per camera are kept).
  std::optional<ViewDetections> Detections(int camera, std::int64_t frame_id) const;
  // One round of the segmentation: per camera the frame id of the
  // frameset's view (-1: none). out: one ViewSegment per camera.
  void Segment(const SegmentationRequest& request, const std::vector<std::int64_t>& frame_ids,
               std::vector<ViewSegment>* out);
  // The published pose (for the detectors' crops), to every node, with the
  // frame ids of its frameset's views (-1: none; the node lets go of those
  // frames and older ones).
  void SendPose(std::int64_t frame,
                const std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>>& canonical,
                const std::vector<std::int64_t>& frame_ids);
  // Every configured node has said its replay is finished.
  bool AllReplaysFinished() const;
  std::vector<NodeLinkStatus> status() const;
  // What the link's thread does with one message from routing id `from`
  // (tests and the fuzz harness; replies are queued as usual). Never throws.
  void HandleMessage(const std::string& from, const void* data, size_t size);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

class CaptureLink {
 public:
  using Clock = std::function<TimestampNs()>;
  struct Handlers {
    // On the link's worker thread; the reply goes out with SendSegment.
    std::function<void(const SegmentationRequest& request,
                       const std::vector<std::pair<int, std::int64_t>>& views,
                       std::uint64_t request_id)>
        segment;
    // The published pose and the frames (studio camera, frame id) of its
    // frameset: this node's views of it, which will not be asked for again.
    std::function<void(std::int64_t frame,
                       const std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>>&,
                       const std::vector<std::pair<int, std::int64_t>>& done)>
        pose;
  };
  // node: this node's entry of `nodes`; cameras: the studio's names by index
  // (ViewFrame and ViewSegment name them). Connects at once (ZeroMQ retries
  // until the fusion node is there).
  CaptureLink(const NodesConfig& nodes, const CaptureNodeConfig& node,
              std::vector<std::string> cameras, Handlers handlers, Clock clock = {});
  ~CaptureLink();  // Stop()
  CaptureLink(const CaptureLink&) = delete;
  CaptureLink& operator=(const CaptureLink&) = delete;

  // Joins the link's threads (a segment handler in progress finishes first);
  // nothing is sent or handled after. Idempotent.
  void Stop();
  // A frame of studio camera `camera` (meta on this node's clock).
  void SendFrame(int camera, const FrameMetadata& meta, const ViewDetections* detections,
                 int detection_age, int width, int height, std::int64_t session_frame);
  void SendSegment(std::uint64_t request_id, int camera, std::int64_t frame_id,
                   const ViewSegment& segment);
  // Its cameras are open (a recorded-rate replay: the fusion node gives the
  // epoch once every node is ready). Said in its Hellos from then on.
  void SetReady();
  // A replay node that has delivered its last frame says so in its Hellos.
  void SetReplayFinished();
  bool accepted() const;        // the fusion node accepted the last Hello
  // The fusion node's replay epoch on this node's clock, once it offered one
  // and the clock offset is known; nullopt before.
  std::optional<TimestampNs> replay_epoch_ns() const;
  std::string refused() const;  // why it refused, if it did
  TimestampNs clock_offset_ns() const;
  bool clock_synchronised() const;
  std::int64_t bytes_sent() const;
  // What the link's thread does with one message from the fusion node
  // (tests and the fuzz harness). Never throws.
  void HandleMessage(const void* data, size_t size);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagecap
