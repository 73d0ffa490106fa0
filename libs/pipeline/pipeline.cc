#include "pipeline/pipeline.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <oneapi/tbb/flow_graph.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/task_arena.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "core/check.h"
#include "core/logging.h"
#include "detection/blazepose.h"
#include "detection/schedule.h"

namespace stagecap {

namespace flow = oneapi::tbb::flow;

namespace {

// Weight of a new measurement in the running means that tell whether the
// tracker keeps up (PipelineOptions::drop_after_ms): about the last 5 framesets.
constexpr double kLoadWeight = 0.2;

std::shared_ptr<spdlog::logger> Log() {
  static auto log = GetLogger("pipeline");
  return log;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

bool PipelineOptions::Check() const {
  return max_in_flight >= 1 && drop_after_ms >= 0 && tracker.Check() && detection_budget_ms >= 0 &&
         detection_max_stride >= 1 && stale_confidence > 0 && stale_confidence <= 1 &&
         thumbnail_width >= 16;
}

struct CapturePipeline::ViewSchedule {
  explicit ViewSchedule(const DetectionScheduleOptions& o) : schedule(o) {}
  DetectionSchedule schedule;
  ViewDetections last;
  bool has_last = false;
};

const char* TrackStateName(TrackState s) {
  switch (s) {
    case TrackState::kSearching:
      return "searching";
    case TrackState::kInitialised:
      return "initialised";
    case TrackState::kTracking:
      return "tracking";
  }
  return "?";
}

struct CapturePipeline::Job {
  std::int64_t index = 0;  // dense submission index (sequencer key)
  std::int64_t frame = 0;
  SyncedFrameset frameset;
  std::vector<ViewDetections> detections;
  std::vector<double> detection_ms;
  std::vector<int> detection_age;  // PipelineViewOutput::detection_age
  std::atomic<int> pending{0};
  PipelineOutput out;
};
using JobPtr = std::shared_ptr<CapturePipeline::Job>;

struct CapturePipeline::LastPose {
  std::mutex mutex;
  bool valid = false;
  std::array<Eigen::Vector3d, kNumCanonicalJoints> joints{};
};

// The threads the graph runs on. TBB sizes its worker pool for a caller
// that joins in (hardware threads - 1 workers), but Submit's thread only
// enqueues and waits: left at the default, the whole graph, the tracker's
// parallel views included, ran on one worker (stagecapd used 1.0 of 2
// cores while bench_tracking, calling Track itself, used 1.85). So the
// graph gets its own arena of hardware-threads slots, none reserved for
// callers, and the process allows that many workers.
struct CapturePipeline::Workers {
  // The cores this process may use (affinity and cgroup limits respected).
  const int threads = std::max(1, tbb::info::default_concurrency());
  tbb::global_control parallelism{tbb::global_control::max_allowed_parallelism,
                                  static_cast<size_t>(threads) + 1};
  tbb::task_arena arena{threads, /*reserved_for_masters=*/0};
};

struct CapturePipeline::Graph {
  flow::graph g;
  flow::limiter_node<JobPtr> limiter;
  std::vector<std::unique_ptr<flow::function_node<JobPtr, JobPtr>>> views;
  flow::multifunction_node<JobPtr, std::tuple<JobPtr>> gather;
  flow::sequencer_node<JobPtr> sequencer;
  flow::function_node<JobPtr, JobPtr> tracker;
  flow::function_node<JobPtr, flow::continue_msg> output;
  std::mutex mutex;
  std::condition_variable freed;

  Graph(CapturePipeline& p, int num_views, int max_in_flight)
      : limiter(g, static_cast<size_t>(max_in_flight)),
        gather(g, flow::unlimited,
               [](const JobPtr& job, auto& ports) {
                 if (job->pending.fetch_sub(1) == 1) std::get<0>(ports).try_put(job);
               }),
        sequencer(g, [](const JobPtr& job) { return static_cast<size_t>(job->index); }),
        tracker(g, flow::serial,
                [&p](const JobPtr& job) {
                  p.TrackJob(*job);
                  return job;
                }),
        output(g, flow::serial, [&p, this](const JobPtr& job) {
          p.Output(*job);
          { std::lock_guard<std::mutex> lock(mutex); }
          freed.notify_all();
          return flow::continue_msg();
        }) {
    for (int v = 0; v < num_views; ++v) {
      views.push_back(std::make_unique<flow::function_node<JobPtr, JobPtr>>(
          g, flow::serial, [&p, v](const JobPtr& job) {
            p.DetectView(*job, v);
            return job;
          }));
      flow::make_edge(limiter, *views.back());
      flow::make_edge(*views.back(), gather);
    }
    flow::make_edge(flow::output_port<0>(gather), sequencer);
    flow::make_edge(sequencer, tracker);
    flow::make_edge(tracker, output);
    flow::make_edge(output, limiter.decrementer());
  }
};

CapturePipeline::CapturePipeline(const Actor& actor, const std::vector<Camera>& cameras,
                                 const PipelineOptions& options, const DetectorFactory& detectors,
                                 Sink sink)
    : actor_(actor),
      cameras_(cameras),
      options_(options),
      sink_(std::move(sink)),
      last_pose_(std::make_unique<LastPose>()) {
  STAGECAP_CHECK(options_.Check());
  STAGECAP_CHECK(!cameras_.empty());
  for (int v = 0; v < static_cast<int>(cameras_.size()); ++v) {
    detectors_.push_back(detectors ? detectors(v) : nullptr);
    if (options_.detection_budget_ms > 0) {
      DetectionScheduleOptions so;
      so.frame_budget_ms = options_.detection_budget_ms;
      so.max_stride = options_.detection_max_stride;
      schedules_.push_back(std::make_unique<ViewSchedule>(so));
    } else {
      schedules_.push_back(nullptr);
    }
  }
  tracker_ = std::make_unique<PoseTracker>(actor_, cameras_, options_.tracker);
  workers_ = std::make_unique<Workers>();
  if (options_.warm_up) {
    // In the workers' arena: its threads are the ones the frames will use.
    double ms = 0;
    workers_->arena.execute([&] { ms = tracker_->WarmUp(); });
    Log()->info("tracker warmed up on a synthetic frame in {:.0f} ms", ms);
  }
  // Built inside the arena: a flow graph spawns its tasks into the arena it
  // was created in, whoever calls try_put.
  workers_->arena.execute([&] {
    graph_ =
        std::make_unique<Graph>(*this, static_cast<int>(cameras_.size()), options_.max_in_flight);
  });
}

CapturePipeline::~CapturePipeline() { Wait(); }

bool CapturePipeline::Submit(SyncedFrameset frameset, std::int64_t frame) {
  STAGECAP_CHECK_MSG(frameset.views.size() == cameras_.size(), "frameset has {} views, {} cameras",
                     frameset.views.size(), cameras_.size());
  ++submitted_;
  auto job = std::make_shared<Job>();
  job->index = next_index_;
  job->frame = frame;
  if (first_timestamp_ns_ < 0) first_timestamp_ns_ = frameset.timestamp_ns;
  job->out.frame = frame;
  job->out.sequence = frameset.sequence;
  job->out.timestamp_ns = std::max<TimestampNs>(0, frameset.timestamp_ns - first_timestamp_ns_);
  TimestampNs capture = 0;
  for (const FramePtr& f : frameset.views) {
    if (f && (capture == 0 || f->meta.host_timestamp_ns < capture))
      capture = f->meta.host_timestamp_ns;
  }
  job->out.capture_host_ns = capture ? capture : frameset.emitted_host_ns;
  const int nv = static_cast<int>(cameras_.size());
  job->detections.resize(nv);
  job->detection_ms.assign(nv, 0);
  job->detection_age.assign(nv, -1);
  job->pending.store(nv);
  job->frameset = std::move(frameset);
  // The interval on the host clock (a replay's own timestamps need not be
  // the pace it is played at).
  const TimestampNs arrived = job->out.capture_host_ns;
  if (last_submit_timestamp_ns_ >= 0 && arrived > last_submit_timestamp_ns_) {
    const double ms = (arrived - last_submit_timestamp_ns_) * 1e-6;
    interval_ms_mean_ =
        interval_ms_mean_ > 0 ? (1 - kLoadWeight) * interval_ms_mean_ + kLoadWeight * ms : ms;
  }
  last_submit_timestamp_ns_ = arrived;
  // Behind for good: the tracker alone takes longer than the framesets come.
  const bool keeping_up = !(interval_ms_mean_ > 0 && tracker_ms_mean_.load() > interval_ms_mean_);
  bool accepted = graph_->limiter.try_put(job);
  if (!accepted && options_.when_behind == WhenBehind::kWait) {
    std::unique_lock<std::mutex> lock(graph_->mutex);
    while (!(accepted = graph_->limiter.try_put(job)))
      graph_->freed.wait_for(lock, std::chrono::milliseconds(1));
  } else if (!accepted && options_.drop_after_ms > 0 && keeping_up) {
    // Counted from the release (a synchronizer on an injected clock, or
    // none, counts from now).
    const TimestampNs now = MonotonicNowNs();
    const TimestampNs released = job->frameset.emitted_host_ns;
    const TimestampNs give_up = (released > 0 && released <= now ? released : now) +
                                static_cast<TimestampNs>(options_.drop_after_ms * 1e6);
    std::unique_lock<std::mutex> lock(graph_->mutex);
    while (!(accepted = graph_->limiter.try_put(job)) && MonotonicNowNs() < give_up)
      graph_->freed.wait_for(lock, std::chrono::milliseconds(1));
  }
  if (!accepted) {
    ++dropped_;
    return false;
  }
  ++next_index_;
  ++accepted_;
  return true;
}

void CapturePipeline::Wait() {
  if (graph_) graph_->g.wait_for_all();
}

PipelineStats CapturePipeline::stats() const {
  PipelineStats s;
  s.submitted = submitted_.load();
  s.accepted = accepted_.load();
  s.dropped = dropped_.load();
  s.completed = completed_.load();
  s.searching = searching_.load();
  s.detector_errors = detector_errors_.load();
  s.detector_runs = detector_runs_.load();
  s.detections_reused = detections_reused_.load();
  s.detection_age_sum = detection_age_sum_.load();
  s.detection_age_count = detection_age_count_.load();
  return s;
}

void CapturePipeline::DetectView(Job& job, int v) {
  JointDetector* detector = detectors_[v].get();
  const FramePtr& view = job.frameset.views[v];
  if (view && options_.given_detections) {
    if (std::optional<ViewDetections> d = options_.given_detections(v, view->meta)) {
      job.detections[v] = *d;
      job.detection_age[v] = 0;
      ++detection_age_count_;
    }
    return;
  }
  if (!detector || !view) return;
  ViewSchedule* sched = schedules_[v].get();
  if (sched && sched->has_last && !sched->schedule.ShouldRun(job.frame)) {
    // Over budget: reuse this view's last detection, trusted less with age.
    const double scale =
        std::pow(options_.stale_confidence, static_cast<double>(sched->schedule.Age(job.frame)));
    job.detections[v] = sched->last;
    for (double& c : job.detections[v].confidence) c *= scale;
    ++detections_reused_;
    detection_age_sum_ += sched->schedule.Age(job.frame);
    ++detection_age_count_;
    job.detection_age[v] = static_cast<int>(sched->schedule.Age(job.frame));
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  DetectionRequest req;
  req.camera = v;
  req.frame = job.frame;
  req.image = view->image;  // shares the pooled buffer
  if (options_.roi_from_track) {
    std::lock_guard<std::mutex> lock(last_pose_->mutex);
    if (last_pose_->valid) req.roi = blazepose::RoiFromWorldJoints(cameras_[v], last_pose_->joints);
  }
  bool detected = true;
  try {
    job.detections[v] = ToViewDetections(detector->Detect(req));
  } catch (const std::exception& e) {
    detected = false;
    ++detector_errors_;
    Log()->warn("camera {} frame {}: detector failed: {}", cameras_[v].name, job.frame, e.what());
  }
  job.detection_ms[v] = MsSince(t0);
  ++detector_runs_;
  if (detected) {
    ++detection_age_count_;  // a fresh detection: age 0
    job.detection_age[v] = 0;
  }
  if (sched) {
    sched->schedule.Report(job.frame, job.detection_ms[v]);
    sched->last = job.detections[v];
    sched->has_last = true;
  }
}

void CapturePipeline::TrackJob(Job& job) {
  const auto t0 = std::chrono::steady_clock::now();
  const int nv = static_cast<int>(cameras_.size());
  PipelineOutput& out = job.out;
  out.views.resize(nv);
  TrackerInput in;
  in.images.resize(nv);
  in.detections = job.detections;
  for (int v = 0; v < nv; ++v) {
    out.views[v].status = job.frameset.status[v];
    if (job.frameset.views[v]) out.views[v].frame_id = job.frameset.views[v]->meta.frame_id;
    if (job.frameset.views[v]) in.images[v] = job.frameset.views[v]->image;
    for (int k = 0; k < kNumCanonicalJoints; ++k)
      out.views[v].detected_joints += job.detections[v].confidence[k] > 0;
    out.views[v].detection_age = job.detection_age[v];
    out.detection_ms = std::max(out.detection_ms, job.detection_ms[v]);
  }
  if (reset_.exchange(false)) {
    tracker_->Reset();  // a new tracker's state, its buffers kept
    std::lock_guard<std::mutex> lock(last_pose_->mutex);
    last_pose_->valid = false;
    Log()->info("tracking reset at frame {}: re-initialising from detections", job.frame);
  }
  for (int v = 0; v < nv; ++v) out.views[v].detections = job.detections[v];
  // The capture nodes' segmentation of this frameset's views (fusion node).
  struct Remote : ViewSegmentation {
    const PipelineOptions* options = nullptr;
    std::vector<std::int64_t> frame_ids;
    void Segment(const SegmentationRequest& r, std::vector<ViewSegment>* out) override {
      options->remote_segmentation(r, frame_ids, out);
    }
  } remote;
  if (options_.remote_segmentation) {
    remote.options = &options_;
    remote.frame_ids.assign(nv, -1);
    for (int v = 0; v < nv; ++v) {
      if (job.frameset.views[v]) remote.frame_ids[v] = job.frameset.views[v]->meta.frame_id;
    }
    in.segmentation = &remote;
  }
  std::vector<cv::Mat> labels;
  try {
    const TrackerResult r = tracker_->Track(in);
    labels = r.labels;
    out.state = r.initialised_now ? TrackState::kInitialised : TrackState::kTracking;
    out.dofs = r.dofs;
    out.canonical = actor_.skeleton.CanonicalPositions(actor_.skeleton.ForwardKinematics(r.dofs));
    for (int v = 0; v < nv; ++v) {
      PipelineViewOutput& vo = out.views[v];
      if (v < static_cast<int>(r.w_s.size())) vo.w_s = r.w_s[v];
      if (v < static_cast<int>(r.w_d.size())) vo.w_d = r.w_d[v];
      if (v < static_cast<int>(r.reliability.size())) vo.reliability = r.reliability[v];
      if (v < static_cast<int>(r.visibility.size())) vo.actor = r.visibility[v];
      if (v < static_cast<int>(r.quality.size())) {
        vo.prior_iou = r.quality[v].prior_iou;
        double change = 0;
        for (double a : r.quality[v].area_change) change = std::max(change, a);
        vo.area_change = change;
      }
    }
    // Per joint: agreement of the projection with the detections,
    // confidence-weighted over the views that detected it.
    const double tau = options_.tracker.detection_tau_px;
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      double num = 0, den = 0;
      for (int v = 0; v < nv; ++v) {
        const double c = in.detections[v].confidence[k];
        if (c <= 0) continue;
        const auto uv = cameras_[v].Project(out.canonical[k]);
        const double e2 = uv ? (*uv - in.detections[v].uv[k]).squaredNorm() : 1e12;
        num += c * std::exp(-e2 / (2 * tau * tau));
        den += c;
      }
      out.confidence[k] = den > 0 ? num / den : 0;
    }
    out.segmentation_ms = r.ms_segmentation;
    out.image_sog_ms = r.ms_image_sog;
    out.optimisation_ms = r.ms_optimisation;
    Log()->debug(
        "frame {}: tracker {:.1f} ms ({}{} rounds, {} prior samples, cut levels {}; segmentation "
        "{:.1f} ms summed over views, optimisation {:.1f} ms)",
        job.frame, MsSince(t0), r.initialised_now ? "initialised, " : "", r.rounds,
        r.prior_samples, r.cut_levels, r.ms_segmentation, r.ms_optimisation);
    std::lock_guard<std::mutex> lock(last_pose_->mutex);
    last_pose_->valid = true;
    last_pose_->joints = out.canonical;
  } catch (const std::exception& e) {
    out.state = TrackState::kSearching;
    out.message = e.what();
    ++searching_;
  }
  if (options_.want_thumbnails && options_.want_thumbnails()) {
    for (int v = 0; v < nv; ++v) {
      const cv::Mat& image = in.images[v];
      if (image.empty()) continue;
      const int w = std::min(options_.thumbnail_width, image.cols);
      const cv::Size size(w, std::max(1, image.rows * w / image.cols));
      cv::resize(image, out.views[v].thumbnail, size, 0, 0, cv::INTER_AREA);
      if (v < static_cast<int>(labels.size()) && !labels[v].empty())
        cv::resize(labels[v], out.views[v].thumbnail_labels, size, 0, 0, cv::INTER_NEAREST);
    }
  }
  // The pooled buffers go back to their cameras now.
  job.frameset.views.clear();
  out.tracker_ms = MsSince(t0);
  // The frame that starts the track (a fit from scratch, fresh appearance
  // models: about 3x a tracked frame) says nothing about keeping up.
  if (out.state != TrackState::kInitialised) {
    const double mean = tracker_ms_mean_.load();
    tracker_ms_mean_.store(mean > 0 ? (1 - kLoadWeight) * mean + kLoadWeight * out.tracker_ms
                                    : out.tracker_ms);
  }
}

void CapturePipeline::Output(Job& job) {
  try {
    sink_(job.out);
  } catch (const std::exception& e) {
    Log()->error("frame {}: output failed: {}", job.frame, e.what());
  }
  ++completed_;
}

}  // namespace stagecap
