#include "pipeline/capture_service.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <deque>
#include <filesystem>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "body/actor.h"
#include "core/logging.h"
#include "core/time.h"
#include "detection/blazepose.h"
#include "detection/external_detector.h"
#include "detection/file_detector.h"
#include "pipeline/frameset_recorder.h"
#include "pipeline/monitor.h"
#include "pipeline/publisher.h"
#include "pipeline/remote_camera.h"
#include "pipeline/vmc.h"
#include "pipeline/vmc_sender.h"
#include "tracking/pose_filter.h"
#include "tracking/tracker.h"

namespace stagecap {

namespace {

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

LatencySummary Summarise(std::vector<double> v) {
  LatencySummary s;
  s.count = static_cast<std::int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1,
                      static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
  };
  s.p50_ms = at(0.5);
  s.p99_ms = at(0.99);
  s.max_ms = v.back();
  return s;
}

}  // namespace

nlohmann::json ServiceStatus::ToJson() const {
  nlohmann::json j;
  j["uptime_s"] = uptime_s;
  j["framesets"] = framesets;
  j["published"] = published;
  j["vmc_sent"] = vmc_sent;
  j["vmc_errors"] = vmc_errors;
  j["dropped"] = dropped;
  j["searching"] = searching;
  j["sync_incomplete"] = sync_incomplete;
  j["sync_dropped"] = sync_dropped;
  j["sync_late"] = sync_late;
  j["latency_ms"] = {{"count", latency.count},
                     {"p50", latency.p50_ms},
                     {"p99", latency.p99_ms},
                     {"max", latency.max_ms}};
  j["stage_ms"] = {{"tracker", mean_tracker_ms},
                   {"detection", mean_detection_ms},
                   {"segmentation", mean_segmentation_ms},
                   {"image_sog", mean_image_sog_ms},
                   {"optimisation", mean_optimisation_ms}};
  j["detector"] = {{"runs", detector_runs},
                   {"reused", detections_reused},
                   {"mean_age_frames", mean_detection_age_frames}};
  j["recording"] = recording;
  if (recording) j["recording_dir"] = recording_dir;
  j["cpu_s"] = cpu_s;
  j["streaming_after_s"] = streaming_after_s;
  nlohmann::json cams = nlohmann::json::array();
  for (size_t i = 0; i < cameras.size(); ++i) {
    const GroupCameraState& c = cameras[i];
    const CameraSyncStats sync = i < camera_sync.size() ? camera_sync[i] : CameraSyncStats{};
    cams.push_back({{"name", c.name},
                    {"status", GroupCameraStatusName(c.status)},
                    {"delivered", c.stats.delivered},
                    {"dropped_no_buffer", c.stats.dropped_no_buffer},
                    {"incomplete", c.stats.incomplete},
                    {"losses", c.stats.losses},
                    {"reconnects", c.reconnects},
                    {"last_error", c.last_error},
                    {"sync", {{"frames_in", sync.frames_in},
                              {"late", sync.late},
                              {"off_grid", sync.off_grid},
                              {"skipped", sync.skipped}}}});
  }
  j["cameras"] = cams;
  j["role"] = role;
  if (!nodes.empty()) {
    nlohmann::json n = nlohmann::json::array();
    for (const NodeLinkStatus& x : nodes) n.push_back(x.ToJson());
    j["nodes"] = n;
  }
  return j;
}

std::unique_ptr<JointDetector> MakeConfiguredDetector(const ServiceConfig& config,
                                                      const std::vector<Camera>& cameras,
                                                      int view) {
  switch (config.detections) {
    case DetectionSource::kNone:
      return nullptr;
    case DetectionSource::kSession: {
      if (!config.replay_session) return nullptr;
      const std::filesystem::path f =
          *config.replay_session / "detections" / (cameras[view].name + ".jsonl");
      if (!std::filesystem::exists(f)) return nullptr;
      std::vector<std::vector<PoseFrame>> per_camera(cameras.size());
      per_camera[view] = ReadPoseFile(f);
      return std::make_unique<FileDetector>(std::move(per_camera));
    }
    case DetectionSource::kBlazePose: {
      const BlazePoseOptions bo =
          BlazePoseOptionsFor(ParseBlazePoseModel(config.blazepose_model),
                              config.blazepose_model_dir.empty() ? DefaultBlazePoseModelDir()
                                                                 : config.blazepose_model_dir);
      return std::make_unique<BlazePoseDetector>(bo);
    }
    case DetectionSource::kExternal:
      return nullptr;  // one shared socket, made by CaptureService
  }
  return nullptr;
}

std::int64_t FramesetFrame(const SyncedFrameset& fs, std::int64_t replay_frames) {
  if (replay_frames > 0) {
    for (const FramePtr& v : fs.views) {
      if (v) return v->meta.frame_id % replay_frames;
    }
  }
  return fs.sequence;
}

struct CaptureService::Impl {
  ServiceConfig config;
  std::shared_ptr<spdlog::logger> log = GetLogger("service");
  std::vector<Camera> cameras;
  Actor actor;
  std::int64_t replay_frames = 0;
  // role fusion: the capture nodes (before group and pipeline, which use it).
  std::unique_ptr<FusionLink> link;
  std::unique_ptr<CameraGroup> group;
  std::unique_ptr<SkeletonPublisher> publisher;
  mutable std::mutex publisher_mutex;
  std::unique_ptr<CapturePipeline> pipeline;
  std::unique_ptr<ControlServer> control;
  std::atomic<bool>* stop = nullptr;
  std::atomic<bool> reset_requested{false};

  // Recording (start/stop from the control thread, Push from the run loop).
  mutable std::mutex recorder_mutex;
  std::unique_ptr<FramesetRecorder> recorder;

  // Statistics (sink thread writes, status readers).
  mutable std::mutex stats_mutex;
  std::vector<double> latencies_ms;        // all
  std::vector<double> interval_latencies;  // since the last status log
  std::vector<CameraSyncStats> sync_at_last_status;  // the LogStatus thread's only
  double sum_tracker = 0, sum_detection = 0, sum_seg = 0, sum_sog = 0, sum_opt = 0;
  std::int64_t outputs = 0;
  std::atomic<std::int64_t> framesets{0};
  TimestampNs start_ns = MonotonicNowNs();
  std::atomic<double> streaming_after_s{0}, cpu_at_streaming_s{0};

  std::unique_ptr<JointDetector> MakeDetector(int view) {
    return MakeConfiguredDetector(config, cameras, view);
  }

  // Output smoothing (smoothing:, tracking/pose_filter.h). Sink runs on the
  // pipeline's output thread, FlushHeldIfStale on the run loop's. With one
  // frame of look-ahead an output waits in `held` for the next one.
  mutable std::mutex output_mutex;
  std::unique_ptr<PoseFilter> smoother;
  std::optional<PipelineOutput> held;
  TimestampNs held_since_ns = 0;
  double output_interval_s = 0;  // running mean of the time between outputs

  // VMC output (publish.vmc): the mapping from the stream header; the sender
  // is retried every kVmcRetryS while its host does not resolve.
  static constexpr double kVmcRetryS = 5;
  std::unique_ptr<VmcMapping> vmc_mapping;
  std::unique_ptr<VmcSender> vmc;
  TimestampNs vmc_retry_ns = 0, vmc_last_warning_ns = 0;
  std::int64_t vmc_errors_warned = 0;

  // The web monitor (monitor:); destroyed first (its status reads the rest).
  std::unique_ptr<MonitorServer> monitor;
  std::atomic<bool> constructed{false};  // the monitor's status waits for it

  void Sink(const PipelineOutput& out) {
    std::lock_guard<std::mutex> lock(output_mutex);
    if (!smoother) return Emit(out);
    if (!out.dofs || out.state == TrackState::kInitialised) FlushHeldLocked();
    if (!out.dofs) return Emit(out);
    const std::optional<Eigen::VectorXd> pose = smoother->Push(*out.dofs, out.timestamp_ns);
    if (smoother->lag_frames() == 0) {
      PipelineOutput now = out;
      SetPose(*pose, &now);
      return Emit(now);
    }
    const TimestampNs now_ns = MonotonicNowNs();
    if (pose && held) {
      SetPose(*pose, &*held);
      Emit(*held);
    }
    if (held) {
      const double dt = NsToSeconds(now_ns - held_since_ns);
      output_interval_s = output_interval_s > 0 ? 0.9 * output_interval_s + 0.1 * dt : dt;
    }
    held = out;
    held_since_ns = now_ns;
  }

  void SetPose(const Eigen::VectorXd& dofs, PipelineOutput* out) const {
    out->dofs = dofs;
    out->canonical = actor.skeleton.CanonicalPositions(actor.skeleton.ForwardKinematics(dofs));
  }

  // Publishes what the smoother holds back (end of the stream, a restart,
  // or no next frame in time).
  void FlushHeldLocked() {
    const std::optional<Eigen::VectorXd> pose = smoother->Flush();
    if (!held) return;
    if (pose) SetPose(*pose, &*held);
    Emit(*held);
    held.reset();
  }
  // "No next frame in time": 2.5 output intervals (the tracker's pace, which
  // may be slower than the cameras'), at least 2 camera periods, at most
  // smoothing.max_gap_s (after which the filter restarts anyway).
  void FlushHeldIfStale(TimestampNs now_ns, bool force) {
    std::lock_guard<std::mutex> lock(output_mutex);
    if (!smoother || !held) return;
    const double fps = config.studio.group.sync.fps > 0 ? config.studio.group.sync.fps : 30.0;
    const double wait_s =
        std::min(std::max(2.5 * output_interval_s, 2.0 / fps), config.smoothing.max_gap_s);
    if (force || now_ns - held_since_ns > SecondsToNs(wait_s)) FlushHeldLocked();
  }

  void SendVmc(const stream::v1::SkeletonFrame& frame) {
    if (!vmc_mapping) return;
    const TimestampNs now = MonotonicNowNs();
    if (!vmc) {
      if (now < vmc_retry_ns) return;
      try {
        vmc = std::make_unique<VmcSender>(*config.vmc);
        log->info("VMC output to {} (rate {})", vmc->destination(),
                  config.vmc->rate_hz > 0 ? fmt::format("{} Hz", config.vmc->rate_hz)
                                          : std::string("every frame"));
      } catch (const std::exception& e) {
        log->error("{}; retrying in {:.0f} s, the ZeroMQ stream goes on", e.what(), kVmcRetryS);
        vmc_retry_ns = now + SecondsToNs(kVmcRetryS);
        return;
      }
    }
    if (!vmc->Due(now)) return;
    if (!vmc->Send(vmc_mapping->Map(frame)) && now - vmc_last_warning_ns > SecondsToNs(5.0)) {
      log->warn("{} ({} failed sends so far, {} since the last warning)", vmc->last_error(),
                vmc->errors(), vmc->errors() - vmc_errors_warned);
      vmc_last_warning_ns = now;
      vmc_errors_warned = vmc->errors();
    }
  }

  // Publishes one output (ZeroMQ, VMC) and counts it.
  void Emit(const PipelineOutput& out) {
    stream::v1::SkeletonFrame frame = MakeSkeletonFrame(actor.skeleton, out);
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      frame.set_dropped_framesets(pipeline ? pipeline->stats().dropped : 0);
    }
    double latency_ms = 0;
    {
      std::lock_guard<std::mutex> lock(publisher_mutex);
      publisher->Publish(frame);
      latency_ms = (MonotonicNowNs() - out.capture_host_ns) * 1e-6;
    }
    SendVmc(frame);
    if (link) {
      std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>> pose;
      if (out.dofs) pose = out.canonical;
      std::vector<std::int64_t> ids;
      for (const PipelineViewOutput& v : out.views) ids.push_back(v.frame_id);
      link->SendPose(out.frame, pose, ids);
    }
    if (monitor) {
      frame.set_latency_ms(latency_ms);  // what the publisher stamped on its copy
      monitor->Publish(frame, out);
    }
    std::lock_guard<std::mutex> lock(stats_mutex);
    latencies_ms.push_back(latency_ms);
    interval_latencies.push_back(latency_ms);
    sum_tracker += out.tracker_ms;
    sum_detection += out.detection_ms;
    sum_seg += out.segmentation_ms;
    sum_sog += out.image_sog_ms;
    sum_opt += out.optimisation_ms;
    ++outputs;
    if (out.state == TrackState::kSearching)
      log->debug("frame {}: searching: {}", out.frame, out.message);
  }

  nlohmann::json HandleControl(const nlohmann::json& req);
  // The monitor's control requests: start_recording without a "dir" records
  // into monitor.recordings_dir/take_<date>_<time>.
  nlohmann::json MonitorControl(nlohmann::json req) {
    if (req["command"] == "start_recording" && !req.contains("dir")) {
      const std::time_t now = std::time(nullptr);
      std::tm tm{};
      localtime_r(&now, &tm);
      char name[32];
      std::strftime(name, sizeof(name), "take_%Y%m%d_%H%M%S", &tm);
      req["dir"] = (std::filesystem::path(config.monitor->recordings_dir) / name).string();
    }
    return HandleControl(req);
  }
  ServiceStatus service_status() const;
  void LogStatus(double interval_s, std::vector<GroupCameraState>* previous);
};

CaptureService::CaptureService(ServiceConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  m.cameras = StudioCameras(m.config.studio);
  if (m.config.replay_session) {
    SessionReader reader(*m.config.replay_session);
    m.replay_frames = reader.num_frames();
  }
  if (m.config.actor) {
    m.actor = LoadActor(*m.config.actor);
  } else {
    m.log->info("no actor file: using the generated default actor");
    m.actor = BuildDefaultActor();
  }
  RefineActorSogForTracking(&m.actor, m.config.pipeline.tracker);  // once, not per tracker reset
  const std::string topic = m.config.topic.empty() ? m.actor.name : m.config.topic;
  StreamDescription d;
  d.actor = topic;
  for (const Camera& c : m.cameras) d.cameras.push_back(c.name);
  d.nominal_fps = m.config.studio.group.sync.fps;
  d.method = TrackingMethodName(m.config.pipeline.tracker.method);
  d.source = m.config.replay_session ? "replay:" + m.config.replay_session->string()
                                     : "live:" + m.config.studio.name;
  d.stream_start_host_ns = MonotonicNowNs();
  const stream::v1::StreamHeader header = MakeStreamHeader(m.actor.skeleton, d);
  m.publisher = std::make_unique<SkeletonPublisher>(m.config.publish, header);
  if (m.config.smoothing_enabled) {
    m.smoother = std::make_unique<PoseFilter>(m.actor.skeleton, m.config.smoothing);
    m.log->info("output smoothing on ({}; smoothing.enabled: false turns it off)",
                m.config.smoothing.lag_frames == 1
                    ? "one frame of look-ahead: a frame is published with the next"
                    : "filter only");
  }
  if (m.config.vmc) {
    try {
      m.vmc_mapping = std::make_unique<VmcMapping>(header);
    } catch (const std::exception& e) {
      m.log->error("{}: no VMC output, the ZeroMQ stream goes on", e.what());
    }
  }
  if (m.config.monitor) {
    m.monitor = std::make_unique<MonitorServer>(
        *m.config.monitor, header, m.cameras,
        [&m](const nlohmann::json& req) { return m.MonitorControl(req); },
        [&m]() -> nlohmann::json {
          if (!m.constructed.load()) return nlohmann::json::object();  // still starting
          return m.service_status().ToJson();
        });
    m.config.pipeline.want_thumbnails = [&m] { return m.monitor && m.monitor->WantThumbnails(); };
    m.config.pipeline.thumbnail_width = m.config.monitor->thumbnail_width;
  }
  if (m.config.role == NodeRole::kFusion) {
    std::vector<std::string> names;
    for (const Camera& c : m.cameras) names.push_back(c.name);
    bool recorded_replay = false;
    for (const CameraConfig& c : m.config.studio.cameras)
      recorded_replay |= c.backend == "replay" && c.replay.pacing == ReplayPacing::kRecorded;
    m.link = std::make_unique<FusionLink>(*m.config.nodes, names, recorded_replay);
    FusionLink* link = m.link.get();
    m.config.pipeline.given_detections = [link](int view, const FrameMetadata& meta) {
      return link->Detections(view, meta.frame_id);
    };
    m.config.pipeline.remote_segmentation =
        [link](const SegmentationRequest& r, const std::vector<std::int64_t>& frame_ids,
               std::vector<ViewSegment>* out) { link->Segment(r, frame_ids, out); };
  }
  // External detections arrive on one PULL socket for every view; a shared
  // detector behind a mutex serves the per-view nodes.
  std::shared_ptr<ExternalDetector> external;
  std::shared_ptr<std::mutex> external_mutex;
  if (m.config.detections == DetectionSource::kExternal) {
    ExternalDetectorOptions eo;
    eo.endpoint = m.config.external_endpoint;
    eo.timeout_ms = m.config.external_timeout_ms;
    for (const Camera& c : m.cameras) eo.camera_names.push_back(c.name);
    external = std::make_shared<ExternalDetector>(eo);
    external_mutex = std::make_shared<std::mutex>();
  }
  struct SharedExternal : JointDetector {
    std::shared_ptr<ExternalDetector> d;
    std::shared_ptr<std::mutex> mutex;
    JointDetection Detect(const DetectionRequest& r) override {
      std::lock_guard<std::mutex> lock(*mutex);
      return d->Detect(r);
    }
    std::string Name() const override { return "external"; }
  };
  m.pipeline = std::make_unique<CapturePipeline>(
      m.actor, m.cameras, m.config.pipeline,
      [&m, external, external_mutex](int view) -> std::unique_ptr<JointDetector> {
        if (external) {
          auto s = std::make_unique<SharedExternal>();
          s->d = external;
          s->mutex = external_mutex;
          return s;
        }
        return m.MakeDetector(view);
      },
      [&m](const PipelineOutput& out) { m.Sink(out); });
  // A consumer-paced replay is held back by its buffer pool: with few
  // buffers the replay cameras wait for the pipeline instead of running ahead
  // and overflowing the synchronizer's queue (which would drop framesets).
  const int replay_buffers = m.config.pipeline.max_in_flight + 3;
  for (CameraConfig& c : m.config.studio.cameras) {
    if (c.backend == "replay" && c.replay.pacing == ReplayPacing::kConsumer)
      c.stream.num_buffers = std::min(c.stream.num_buffers, replay_buffers);
  }
  SynchronizerOptions& so = m.config.studio.group.sync;
  so.queue_capacity = std::max(so.queue_capacity, replay_buffers);
  if (m.link) {
    // The capture nodes' cameras: frames without pixels (remote_camera.h).
    std::vector<GroupCamera> remote;
    for (int c = 0; c < static_cast<int>(m.cameras.size()); ++c) {
      GroupCamera g;
      g.device = std::make_unique<RemoteCamera>(m.cameras[c].name, *m.link, c);
      g.config.width = g.config.height = 16;  // pooled buffers hold no image
      g.config.fps = m.config.studio.group.sync.fps;
      g.config.num_buffers = 64;
      // Lost after 10 frame periods without a frame (at least 0.3 s): the
      // synchronizer then stops waiting for its views (a frameset waits for a
      // missing view until its deadline: latency, while it is not lost).
      // (A replay's frames come at fps x speed; a consumer-paced one's when the
      // fusion node takes them: then only its node's loss counts.)
      double speed = 1;
      bool consumer = false;
      for (const CameraConfig& cc : m.config.studio.cameras) {
        if (cc.name != m.cameras[c].name || cc.backend != "replay") continue;
        speed = cc.replay.speed;
        consumer = cc.replay.pacing == ReplayPacing::kConsumer;
      }
      g.config.loss_timeout_s = consumer ? 1e9 : std::max(0.3, 10.0 / (g.config.fps * speed));
      remote.push_back(std::move(g));
    }
    CameraGroupOptions go = m.config.studio.group;
    // A rejoining node's cameras stream again within half a second of its Hello.
    go.reconnect_interval_s = std::min(go.reconnect_interval_s, 0.5);
    m.group = std::make_unique<CameraGroup>(std::move(remote), go);
  } else {
    m.group =
        std::make_unique<CameraGroup>(MakeGroupCameras(m.config.studio), m.config.studio.group);
  }
  if (!m.config.control.endpoint.empty()) {
    m.control = std::make_unique<ControlServer>(
        m.config.control, [&m](const nlohmann::json& req) { return m.HandleControl(req); });
  }
  m.constructed = true;
}

CaptureService::~CaptureService() {
  impl_->monitor.reset();
  if (impl_->control) impl_->control.reset();
  if (impl_->pipeline) impl_->pipeline->Wait();
  if (impl_->group) impl_->group->Stop();
}

std::string CaptureService::publish_endpoint() const { return impl_->publisher->bound_endpoint(); }
int CaptureService::monitor_port() const { return impl_->monitor ? impl_->monitor->port() : 0; }
std::string CaptureService::control_endpoint() const {
  return impl_->control ? impl_->control->bound_endpoint() : "";
}

nlohmann::json CaptureService::Impl::HandleControl(const nlohmann::json& req) {
  using Verb = ControlCommand::Verb;
  const ControlCommand command = ParseControlCommand(req);
  if (command.verb == Verb::kStatus) return {{"ok", true}, {"status", service_status().ToJson()}};
  if (command.verb == Verb::kReset) {
    pipeline->RequestReset();
    return {{"ok", true}};
  }
  if (command.verb == Verb::kShutdown) {
    if (stop) stop->store(true);
    return {{"ok", true}};
  }
  if (command.verb == Verb::kStartRecording) {
    if (link)
      throw std::runtime_error(
          "a fusion node holds no images: record on the capture nodes' machines (stagecap "
          "record) or with a single-process stagecapd");
    std::lock_guard<std::mutex> lock(recorder_mutex);
    if (recorder) throw std::runtime_error("already recording to " + recorder->dir().string());
    SessionInfo info;
    info.name = config.studio.name;
    info.fps = config.studio.group.sync.fps;
    info.codec = config.studio.recording.codec;
    info.actor = config.actor ? config.actor->string() : "default";
    info.provenance["generator"] = "stagecapd";
    info.provenance["config"] = config.studio.source;
    FramesetRecorderOptions ro;
    ro.queue_capacity = config.studio.recording.writer_queue;
    ro.checkpoint_s = config.studio.recording.checkpoint_s;
    recorder = std::make_unique<FramesetRecorder>(command.dir, info, cameras, ro);
    log->info("recording to {}", recorder->dir().string());
    return {{"ok", true}, {"dir", recorder->dir().string()}};
  }
  // Verb::kStopRecording
  std::unique_ptr<FramesetRecorder> r;
  {
    std::lock_guard<std::mutex> lock(recorder_mutex);
    r = std::move(recorder);
  }
  if (!r) throw std::runtime_error("not recording");
  const FramesetRecorderStats s = r->Stop();
  const std::string dir = r->dir().string();
  std::int64_t dropped = 0;
  for (auto d : s.dropped) dropped += d;
  log->info("recording {} closed: {} framesets, {} frames dropped by the writers",
            r->dir().string(), s.framesets, dropped);
  r.reset();
#if defined(__GLIBC__)
  // The writers' threads allocated in malloc arenas of their own, which glibc
  // keeps after the threads end: without giving those pages back, each take
  // left the daemon 8-30 MB larger until the arenas ran out (bench_soak:
  // +21 % RSS over 30 minutes with a take every 5; docs/hardening.md).
  malloc_trim(0);
#endif
  return {{"ok", true}, {"dir", dir}, {"frames", s.framesets}, {"writer_dropped", dropped}};
}

ServiceStatus CaptureService::Impl::service_status() const {
  ServiceStatus s;
  s.uptime_s = NsToSeconds(MonotonicNowNs() - start_ns);
  s.framesets = framesets.load();
  s.role = NodeRoleName(config.role);
  if (link) s.nodes = link->status();
  const PipelineStats ps = pipeline->stats();
  s.dropped = ps.dropped;
  s.searching = ps.searching;
  s.detector_runs = ps.detector_runs;
  s.detections_reused = ps.detections_reused;
  if (ps.detection_age_count > 0)
    s.mean_detection_age_frames =
        static_cast<double>(ps.detection_age_sum) / ps.detection_age_count;
  const SynchronizerStats ss = group->sync().stats();
  s.sync_incomplete = ss.incomplete;
  s.sync_dropped = ss.dropped_overload;
  for (const CameraSyncStats& c : ss.cameras) s.sync_late += c.late;
  s.camera_sync = ss.cameras;
  s.cameras = group->status();
  {
    std::lock_guard<std::mutex> lock(publisher_mutex);
    s.published = publisher->published();
  }
  {
    std::lock_guard<std::mutex> lock(output_mutex);
    if (vmc) {
      s.vmc_sent = vmc->sent();
      s.vmc_errors = vmc->errors();
    }
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    s.latency = Summarise(latencies_ms);
    if (outputs > 0) {
      s.mean_tracker_ms = sum_tracker / outputs;
      s.mean_detection_ms = sum_detection / outputs;
      s.mean_segmentation_ms = sum_seg / outputs;
      s.mean_image_sog_ms = sum_sog / outputs;
      s.mean_optimisation_ms = sum_opt / outputs;
    }
  }
  {
    std::lock_guard<std::mutex> lock(recorder_mutex);
    s.recording = recorder != nullptr;
    if (recorder) s.recording_dir = recorder->dir().string();
  }
  s.cpu_s = CpuSeconds();
  s.streaming_after_s = streaming_after_s.load();
  s.cpu_at_streaming_s = cpu_at_streaming_s.load();
  return s;
}

void CaptureService::Impl::LogStatus(double interval_s, std::vector<GroupCameraState>* previous) {
  const ServiceStatus s = service_status();
  std::vector<double> lat;
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    lat.swap(interval_latencies);
  }
  const LatencySummary l = Summarise(lat);
  std::string cams;
  const SynchronizerStats sync_now = group->sync().stats();
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    const auto& now = s.cameras[c];
    const std::int64_t before = c < previous->size() ? (*previous)[c].stats.delivered : 0;
    const std::int64_t drops_before =
        c < previous->size() ? (*previous)[c].stats.dropped_no_buffer : 0;
    cams += fmt::format(" {}={} {:.1f}fps drops {}", now.name, GroupCameraStatusName(now.status),
                        (now.stats.delivered - before) / interval_s,
                        now.stats.dropped_no_buffer - drops_before);
    // Frames the synchronizer could not place with their frameset (late:
    // after it was emitted; off-grid: further from the camera's rhythm than
    // the tolerance) and slots the camera delivered no frame for (skipped),
    // shown when there were any in the interval.
    if (c < sync_now.cameras.size()) {
      const CameraSyncStats& sn = sync_now.cameras[c];
      const CameraSyncStats sb =
          c < sync_at_last_status.size() ? sync_at_last_status[c] : CameraSyncStats{};
      if (sn.late > sb.late || sn.off_grid > sb.off_grid || sn.skipped > sb.skipped)
        cams += fmt::format(" late {} off-grid {} skipped {}", sn.late - sb.late,
                            sn.off_grid - sb.off_grid, sn.skipped - sb.skipped);
    }
  }
  sync_at_last_status = sync_now.cameras;
  *previous = s.cameras;
  if (config.vmc) cams += fmt::format("; VMC sent {} (failed {})", s.vmc_sent, s.vmc_errors);
  const PipelineStats ps = pipeline->stats();
  if (ps.detector_runs + ps.detections_reused > 0)
    cams +=
        fmt::format("; detector runs {}, reused {} (budget {:.1f} ms/view, mean age {:.1f} frames)",
                    ps.detector_runs, ps.detections_reused, config.pipeline.detection_budget_ms,
                    ps.detection_age_count > 0
                        ? static_cast<double>(ps.detection_age_sum) / ps.detection_age_count
                        : 0.0);
  // Per-stage budgets of SPEC.md's real-time budget at this frame rate:
  // segmentation 5 ms and image SoG 1 ms per view and round (summed over the
  // views, one round), the optimisation 8 ms, the tracker node one frame
  // period.
  const double views = static_cast<double>(s.cameras.size());
  const double fps = config.studio.group.sync.fps > 0 ? config.studio.group.sync.fps : 30.0;
  const double frame_ms = 1000.0 / fps;
  log->info(
      "status: {:.1f} msg/s, published {}, dropped {} (pipeline) {} (sync), searching {}; "
      "latency p50 {:.1f} ms p99 {:.1f} ms; stage ms (mean / budget): detection {:.1f} "
      "segmentation {:.1f} / {:.0f} image-SoG {:.1f} / {:.0f} optimisation {:.1f} / 8 tracker "
      "{:.1f} / {:.1f};{}",
      l.count / interval_s, s.published, s.dropped, s.sync_dropped, s.searching, l.p50_ms, l.p99_ms,
      s.mean_detection_ms, s.mean_segmentation_ms, 5 * views, s.mean_image_sog_ms, views,
      s.mean_optimisation_ms, s.mean_tracker_ms, frame_ms, cams);
  for (const NodeLinkStatus& n : s.nodes) {
    log->info(
        "node {}: {}, {} frames ({:.0f} B each), {} segments ({:.0f} B each; {} late, {} "
        "missing), {:.2f} MB to it, {} messages dropped, {} rejoins, clock offset {:.3f} ms{}",
        n.name, n.connected ? "connected" : "NOT CONNECTED", n.frames,
        n.frames > 0 ? static_cast<double>(n.frame_bytes) / n.frames : 0.0, n.segments,
        n.segments > 0 ? static_cast<double>(n.segment_bytes) / n.segments : 0.0, n.segments_late,
        n.segments_missing, n.bytes_to_node * 1e-6, n.dropped, n.rejoins, n.clock_offset_ns * 1e-6,
        n.clock_synchronised ? "" : " (not synchronised)");
  }
  if (s.mean_tracker_ms > frame_ms && s.published > 0)
    log->warn(
        "the tracker takes {:.1f} ms per frameset, over the {:.1f} ms of one frame at {:.0f} "
        "fps: {}",
        s.mean_tracker_ms, frame_ms, fps,
        config.pipeline.when_behind == WhenBehind::kDrop
            ? "framesets are dropped"
            : "the replay runs slower than recorded (when_behind: wait)");
}

ServiceStatus CaptureService::status() const { return impl_->service_status(); }

int CaptureService::Run(std::atomic<bool>& stop) {
  Impl& m = *impl_;
  m.stop = &stop;
  m.start_ns = MonotonicNowNs();
  if (m.config.replay_session && m.config.replay_start_delay_s > 0) {
    const TimestampNs until = m.start_ns + SecondsToNs(m.config.replay_start_delay_s);
    while (!stop.load() && MonotonicNowNs() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (m.link) {
    // The capture nodes' cameras first (at most 10 s; the watchdog takes any
    // later).
    const TimestampNs until = MonotonicNowNs() + SecondsToNs(10.0);
    auto all = [&] {
      for (int c = 0; c < static_cast<int>(m.cameras.size()); ++c) {
        if (m.link->LastFrameNs(c) < 0) return false;
      }
      return true;
    };
    while (!stop.load() && !all() && MonotonicNowNs() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::vector<std::string> errors = m.group->Start();
  if (m.link) m.link->StartDelivery();  // the frames that came meanwhile, together
  m.cpu_at_streaming_s = CpuSeconds();
  m.streaming_after_s = NsToSeconds(MonotonicNowNs() - m.start_ns);
  for (const std::string& e : errors) m.log->error("{}", e);
  if (!errors.empty())
    m.log->warn("{} of {} cameras did not start; the others stream, the watchdog retries",
                errors.size(), m.cameras.size());
  m.log->info("streaming {} cameras, publishing on {}{}", m.cameras.size(),
              m.publisher->bound_endpoint(),
              m.control ? ", control on " + m.control->bound_endpoint() : "");
  const bool ends = m.config.replay_session && m.config.exit_at_end;
  std::vector<ReplayCamera*> replays;
  for (int c = 0; c < m.group->num_cameras(); ++c) {
    if (auto* r = dynamic_cast<ReplayCamera*>(&m.group->camera(c))) replays.push_back(r);
  }
  TimestampNs last_status = MonotonicNowNs(), last_drop_log = 0;
  std::int64_t drops_logged = 0;
  std::vector<GroupCameraState> previous = m.group->status();
  bool flushed = false;
  int exit_code = 0;
  while (!stop.load()) {
    std::optional<SyncedFrameset> fs = m.group->sync().Pop(SecondsToNs(0.05));
    const TimestampNs now = MonotonicNowNs();
    if (fs) {
      ++m.framesets;
      {
        std::lock_guard<std::mutex> lock(m.recorder_mutex);
        if (m.recorder) m.recorder->Push(*fs);
      }
      const std::int64_t frame = FramesetFrame(*fs, m.config.replay_session ? m.replay_frames : 0);
      if (!m.pipeline->Submit(std::move(*fs), frame)) {
        const std::int64_t dropped = m.pipeline->stats().dropped;
        if (now - last_drop_log > SecondsToNs(1.0)) {
          m.log->warn(
              "pipeline behind the cameras: {} framesets dropped ({} since the last "
              "warning)",
              dropped, dropped - drops_logged);
          last_drop_log = now;
          drops_logged = dropped;
        }
      }
    } else {
      std::lock_guard<std::mutex> lock(m.publisher_mutex);
      m.publisher->PublishHeaderIfDue();
    }
    m.FlushHeldIfStale(now, /*force=*/false);
    if (now - last_status >= SecondsToNs(m.config.status_interval_s)) {
      m.LogStatus(NsToSeconds(now - last_status), &previous);
      last_status = now;
    }
    if (ends && (!replays.empty() || m.link) && !fs) {
      const bool all_done = m.link ? m.link->AllReplaysFinished()
                                   : std::all_of(replays.begin(), replays.end(),
                                                 [](ReplayCamera* r) { return r->finished(); });
      if (all_done && !flushed) {
        m.group->sync().Flush();  // the last framesets, complete or not
        flushed = true;
      } else if (all_done && flushed) {
        m.log->info("replay finished: {} framesets", m.framesets.load());
        break;
      }
    }
    if (ends && m.framesets.load() == 0 && NsToSeconds(now - m.start_ns) > 30 &&
        errors.size() == m.cameras.size() && !m.link) {
      m.log->error("no camera of the replay started");
      exit_code = 3;
      break;
    }
  }
  m.log->info("stopping: finishing {} framesets in flight",
              m.pipeline->stats().accepted - m.pipeline->stats().completed);
  m.pipeline->Wait();
  m.FlushHeldIfStale(MonotonicNowNs(), /*force=*/true);
  m.group->Stop();
  {
    std::unique_ptr<FramesetRecorder> r;
    {
      std::lock_guard<std::mutex> lock(m.recorder_mutex);
      r = std::move(m.recorder);
    }
    if (r) {
      const FramesetRecorderStats s = r->Stop();
  const std::string dir = r->dir().string();
      m.log->info("recording {} closed: {} framesets", r->dir().string(), s.framesets);
    }
  }
  {
    std::lock_guard<std::mutex> lock(m.publisher_mutex);
    m.publisher->PublishHeaderIfDue();
  }
  m.LogStatus(std::max(1e-3, NsToSeconds(MonotonicNowNs() - last_status)), &previous);
  return exit_code;
}

}  // namespace stagecap
