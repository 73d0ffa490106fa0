#pragma once
// CapturePipeline: the per-frameset processing graph of stagecapd, a oneTBB
// flow graph:
//
//   Submit -> limiter (max_in_flight tokens)
//          -> per-view detection nodes (one per camera, serial each: a
//             detector is single-threaded; the views run in parallel)
//          -> gather (the last view to finish forwards the job)
//          -> sequencer (submission order)
//          -> tracker node (serial: PoseTracker::Track, which segments the
//             views in parallel inside, oneTBB parallel_for, K rounds)
//          -> output node (serial: the sink, then the token goes back to the
//             limiter's decrement port).
//
// Why segmentation sits inside the tracker node: every round's segmentation
// uses the pose prior of the current estimate, which needs the previous
// frameset's result, so it cannot start before the tracker has finished the
// previous frameset; detection does not, so the detection of frameset t+1
// overlaps the tracking of t (with max_in_flight >= 2).
//
// Backpressure: with WhenBehind::kDrop, a frameset that finds no free token
// waits at most until drop_after_ms after its release by the synchronizer,
// then is dropped, counted, and Submit returns false (live cameras: the
// pipeline never queues without bound and never stalls acquisition). kWait blocks Submit until a token frees (replays that must
// not skip frames; the synchronizer's own bounded queue then absorbs or drops).
//
// Frames travel as the synchronizer's pooled handles (never copied); a job
// releases them after the tracker node. Every accepted frameset yields exactly
// one PipelineOutput, in submission order: tracking, or searching (no pose
// yet / initialisation impossible, with the reason) — never silence.
// Exceptions of detectors and the tracker are caught in the nodes.
//
// Threading: Submit from one thread; RequestReset and stats from any; the sink
// runs on a oneTBB worker, one call at a time. Wait() blocks until every
// accepted frameset has left the sink.

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "acquisition/synchronizer.h"
#include "body/actor.h"
#include "core/camera.h"
#include "core/joints.h"
#include "detection/joint_detector.h"
#include "tracking/tracker.h"

namespace stagecap {

enum class WhenBehind { kDrop, kWait };

struct PipelineOptions {
  TrackerOptions tracker;
  int max_in_flight = 2;  // >= 1 framesets inside the graph at once
  WhenBehind when_behind = WhenBehind::kDrop;
  // kDrop: a frameset that finds no free token waits for one until
  // drop_after_ms after the synchronizer released it, then is dropped. This
  // absorbs the bursts the synchronizer releases at once (the framesets that
  // waited for a camera just declared lost). 0 = drop at once. 100 ms: three
  // frames at 30 fps. It applies only while the tracker keeps up: when its
  // recent time per frameset exceeds the interval between framesets (the
  // pipeline is behind for good, not in a burst), a frameset without a free
  // token is dropped at once, since waiting would only add latency (60 fps
  // on 4 VGA views here: p50 133 -> 33 ms, and more framesets published).
  double drop_after_ms = 100;  // >= 0
  // Detections are requested with a crop around the last tracked pose's
  // projection (BlazePose), else without (the detector searches).
  bool roi_from_track = true;
  // Before the first frameset: one tracker frame on a synthetic view of the
  // actor, then forgotten (PoseTracker::WarmUp). The first real frame then
  // skips the heap growth, page faults and first-call set-ups that made it
  // the stream's latency tail (docs/service.md); costs one frame at start.
  bool warm_up = true;
  // Detection budget per view and frame (detection/schedule.h): when a
  // view's detector takes longer, it runs every k-th frame and the frames in
  // between reuse its last detection with the confidence scaled by
  // stale_confidence^age. 0 = detect every frame (recorded / external
  // detections, replays that must match offline tracking).
  double detection_budget_ms = 0;  // >= 0
  int detection_max_stride = 8;    // >= 1
  double stale_confidence = 0.7;   // (0, 1]
  // A monitor's request for thumbnails (monitor.h): asked once per
  // frameset on the tracker's thread; when it returns true the views'
  // images and labels are downscaled to thumbnail_width into the output.
  // Unset: never.
  std::function<bool()> want_thumbnails;
  int thumbnail_width = 320;  // >= 16 px
  // A fusion node's views come from capture nodes (node_link.h): their
  // detections come with the frames, and the full method's segmentation runs
  // where the images are. given_detections (set: instead of the detectors)
  // returns the detections of view `view`'s frame (nullopt: none);
  // remote_segmentation (set: instead of the tracker's own) answers each
  // round's SegmentationRequest, given per view the frameset's frame id (-1:
  // no view). Both are called on the pipeline's nodes, concurrently for
  // different views.
  std::function<std::optional<ViewDetections>(int view, const FrameMetadata& meta)>
      given_detections;
  std::function<void(const SegmentationRequest& request, const std::vector<std::int64_t>& frame_ids,
                     std::vector<ViewSegment>* out)>
      remote_segmentation;
  bool Check() const;
};

enum class TrackState { kSearching, kInitialised, kTracking };
const char* TrackStateName(TrackState s);

struct PipelineViewOutput {
  ViewStatus status = ViewStatus::kMissing;
  std::int64_t frame_id = -1;  // the camera's frame counter of the view, -1: none
  ActorVisibility actor = ActorVisibility::kNoImage;  // the tracker's view of the actor
  double w_s = 0, w_d = 0, reliability = 0, prior_iou = 0, area_change = 0;
  int detected_joints = 0;
  // Frames between the detection the tracker got and this frameset (0: its
  // own frame; > 0: a reused detection), -1 when there was none.
  int detection_age = -1;
  ViewDetections detections;  // the 2D joints the tracker got (pixels of the full image)
  // Only when PipelineOptions::want_thumbnails asked: the view's image (BGR)
  // and, for the full method, its material labels (CV_8U), downscaled to
  // thumbnail_width; empty otherwise.
  cv::Mat thumbnail, thumbnail_labels;
};

struct PipelineOutput {
  std::int64_t frame = 0;           // session frame when replaying, else the frameset sequence
  std::int64_t sequence = 0;        // synchronizer sequence
  TimestampNs timestamp_ns = 0;     // relative to the first submitted frameset
  TimestampNs capture_host_ns = 0;  // earliest view's host arrival (CLOCK_MONOTONIC)
  TrackState state = TrackState::kSearching;
  std::string message;  // why searching (empty when tracking)
  std::optional<Eigen::VectorXd> dofs;
  std::array<Eigen::Vector3d, kNumCanonicalJoints> canonical{};  // world, m (with dofs)
  std::array<double, kNumCanonicalJoints> confidence{};          // [0, 1]
  std::vector<PipelineViewOutput> views;
  double detection_ms = 0;  // max over the views' nodes
  double segmentation_ms = 0, image_sog_ms = 0, optimisation_ms = 0, tracker_ms = 0;
};

struct PipelineStats {
  std::int64_t submitted = 0;  // framesets offered
  std::int64_t accepted = 0;
  std::int64_t dropped = 0;    // no token (kDrop)
  std::int64_t completed = 0;  // left the sink
  std::int64_t searching = 0;  // outputs without a pose
  std::int64_t detector_errors = 0;
  std::int64_t detector_runs = 0;      // over all views
  std::int64_t detections_reused = 0;  // view-frames that reused an older detection
  std::int64_t detection_age_sum = 0;  // frames, over the view-frames that had a detection
  std::int64_t detection_age_count = 0;
};

class CapturePipeline {
 public:
  using Sink = std::function<void(const PipelineOutput&)>;
  // Makes the detector of one view; may return null (no detections for it).
  using DetectorFactory = std::function<std::unique_ptr<JointDetector>(int view)>;

  // `actor` and `cameras` must outlive the pipeline. The sink must not throw
  // (what it throws is logged and swallowed).
  CapturePipeline(const Actor& actor, const std::vector<Camera>& cameras,
                  const PipelineOptions& options, const DetectorFactory& detectors, Sink sink);
  ~CapturePipeline();  // waits for the framesets in flight
  CapturePipeline(const CapturePipeline&) = delete;
  CapturePipeline& operator=(const CapturePipeline&) = delete;

  // `frame`: the number reported in the output (session frame when replaying).
  // Returns false when the frameset was dropped (kDrop and no token free).
  bool Submit(SyncedFrameset frameset, std::int64_t frame);
  void Wait();
  // The next frameset starts a new track (re-initialisation from detections).
  void RequestReset() { reset_.store(true); }
  PipelineStats stats() const;

  struct Job;  // internal: one frameset inside the graph

 private:
  struct Graph;
  void DetectView(Job& job, int view);
  void TrackJob(Job& job);
  void Output(Job& job);

  const Actor& actor_;
  const std::vector<Camera>& cameras_;
  PipelineOptions options_;
  Sink sink_;
  std::vector<std::unique_ptr<JointDetector>> detectors_;
  struct ViewSchedule;
  std::vector<std::unique_ptr<ViewSchedule>> schedules_;  // per view (its node only)
  std::unique_ptr<PoseTracker> tracker_;
  std::atomic<bool> reset_{false};
  struct Workers;
  std::unique_ptr<Workers> workers_;  // before graph_: outlives it
  std::unique_ptr<Graph> graph_;
  std::int64_t next_index_ = 0;
  TimestampNs first_timestamp_ns_ = -1;
  // Whether the tracker keeps up (drop_after_ms): running means (weight
  // kLoadWeight) of its ms per frameset and of the ms between the framesets'
  // capture host times; 0 before the first. The interval is Submit's, the
  // tracker time the tracker node's.
  TimestampNs last_submit_timestamp_ns_ = -1;
  double interval_ms_mean_ = 0;
  std::atomic<double> tracker_ms_mean_{0};
  // The last tracked pose's canonical joints, for the detectors' crops.
  struct LastPose;
  std::unique_ptr<LastPose> last_pose_;
  std::atomic<std::int64_t> submitted_{0}, accepted_{0}, dropped_{0}, completed_{0}, searching_{0},
      detector_errors_{0}, detector_runs_{0}, detections_reused_{0}, detection_age_sum_{0},
      detection_age_count_{0};
};

}  // namespace stagecap
