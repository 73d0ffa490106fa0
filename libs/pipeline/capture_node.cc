#include "pipeline/capture_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include "acquisition/camera_group.h"
#include "acquisition/replay_camera.h"
#include "body/actor.h"
#include "core/check.h"
#include "core/logging.h"
#include "detection/blazepose.h"
#include "detection/schedule.h"
#include "io/session.h"
#include "pipeline/capture_service.h"
#include "pipeline/node_link.h"
#include "tracking/tracker.h"
#include "tracking/view_segmentation.h"

namespace stagecap {

namespace {
std::shared_ptr<spdlog::logger> Log() { return GetLogger("nodes"); }
}  // namespace

struct CaptureNode::Impl {
  ServiceConfig config;
  CaptureNodeConfig node;
  std::vector<Camera> cameras;     // every studio camera, by studio index
  std::vector<std::string> names;  // their names
  std::vector<int> mine;           // studio index of each group camera
  Actor actor;
  std::int64_t replay_frames = 0;
  StudioConfig studio;                 // this node's cameras only
  std::unique_ptr<CameraGroup> group;  // made by Run (a replay's epoch comes from the fusion node)
  std::vector<std::unique_ptr<JointDetector>> detectors;  // by group camera
  // pipeline.detection_budget_ms > 0: per group camera when to detect, and
  // the last detection the frames in between reuse (as in one process).
  struct Schedule {
    explicit Schedule(const DetectionScheduleOptions& o) : schedule(o) {}
    DetectionSchedule schedule;
    std::optional<ViewDetections> last;
  };
  std::vector<std::unique_ptr<Schedule>> schedules;
  std::unique_ptr<ViewSegmenters> segmenters;
  std::unique_ptr<CaptureLink> link;

  // Frames held for segmentation requests, per studio camera, oldest first.
  mutable std::mutex held_mutex;
  std::vector<std::deque<FramePtr>> held;
  std::int64_t expired = 0;

  // The last published pose (for the detectors' crops).
  std::mutex pose_mutex;
  std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>> pose;

  std::atomic<std::int64_t> frames_sent{0}, requests{0}, views_segmented{0}, views_not_held{0};
  std::atomic<TimestampNs> last_request_ns{0};
  mutable std::mutex stats_mutex;
  double segment_ms_sum = 0, detect_ms_sum = 0;
  std::int64_t detect_count = 0;

  void Segment(const SegmentationRequest& request,
               const std::vector<std::pair<int, std::int64_t>>& views, std::uint64_t id) {
    last_request_ns = MonotonicNowNs();
    ++requests;
    // The samples must be poses of this node's skeleton (the nodes and the
    // fusion node share the actor): anything else is refused, every view
    // answered without an image so the fusion node does not wait.
    const int dofs = actor.skeleton.num_dofs();
    const bool valid =
        !request.sample_dofs.empty() &&
        std::all_of(request.sample_dofs.begin(), request.sample_dofs.end(),
                    [&](const Eigen::VectorXd& q) { return q.size() == dofs && q.allFinite(); });
    if (!valid) {
      Log()->error(
          "capture node '{}': a segmentation request with {} samples of {} DOFs, this "
          "node's actor has {} (do the nodes share the actor?): refused",
          node.name, request.sample_dofs.size(),
          request.sample_dofs.empty() ? 0 : request.sample_dofs[0].size(), dofs);
      for (const auto& [c, frame_id] : views) link->SendSegment(id, c, frame_id, ViewSegment{});
      return;
    }
    std::vector<cv::Mat> images(cameras.size());
    std::vector<FramePtr> keep;  // alive while segmenting
    {
      std::lock_guard<std::mutex> lock(held_mutex);
      for (const auto& [c, frame_id] : views) {
        auto& q = held[c];
        // Frames before the one asked for will not be asked for again.
        while (!q.empty() && q.front()->meta.frame_id < frame_id) q.pop_front();
        if (!q.empty() && q.front()->meta.frame_id == frame_id) {
          keep.push_back(q.front());
          images[c] = q.front()->image;
        }
      }
    }
    const PriorSamples samples = PriorSamplesFromPoses(actor, request.sample_dofs, request.prior);
    std::vector<ViewSegment> out;
    const auto t0 = std::chrono::steady_clock::now();
    segmenters->Segment(request, samples, images, &out);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    for (const auto& [c, frame_id] : views) {
      if (!out[c].has_image) {
        ++views_not_held;
        Log()->debug("camera '{}' frame {}: asked to segment a frame this node no longer holds",
                     names[c], frame_id);
      } else {
        ++views_segmented;
      }
      link->SendSegment(id, c, frame_id, out[c]);
    }
    std::lock_guard<std::mutex> lock(stats_mutex);
    segment_ms_sum += ms;
  }
};

CaptureNode::CaptureNode(ServiceConfig config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  STAGECAP_CHECK(m.config.role == NodeRole::kCapture && m.config.nodes);
  const CaptureNodeConfig* node = m.config.nodes->Find(m.config.node);
  STAGECAP_CHECK(node != nullptr);
  m.node = *node;
  if (m.config.detections == DetectionSource::kExternal)
    throw ConfigError(
        "pipeline.detections: external detections are not taken by capture nodes (yet): use "
        "session, blazepose or none");
  m.cameras = StudioCameras(m.config.studio);
  for (const Camera& c : m.cameras) m.names.push_back(c.name);
  if (m.config.replay_session)
    m.replay_frames = SessionReader(*m.config.replay_session).num_frames();
  if (m.config.actor) {
    m.actor = LoadActor(*m.config.actor);
  } else {
    m.actor = BuildDefaultActor();
  }
  // As the fusion node's tracker holds it: the same prior from the same DOFs.
  RefineActorSogForTracking(&m.actor, m.config.pipeline.tracker);
  // Only this node's cameras.
  StudioConfig& studio = m.studio;
  studio = m.config.studio;
  studio.cameras.clear();
  for (const std::string& name : m.node.cameras) {
    for (size_t c = 0; c < m.config.studio.cameras.size(); ++c) {
      if (m.config.studio.cameras[c].name != name) continue;
      CameraConfig cc = m.config.studio.cameras[c];
      // A consumer-paced replay waits for buffers: held frames pace it.
      if (cc.backend == "replay" && cc.replay.pacing == ReplayPacing::kConsumer)
        cc.stream.num_buffers = m.node.frame_buffer;
      studio.cameras.push_back(cc);
      m.mine.push_back(static_cast<int>(c));
    }
  }
  STAGECAP_CHECK(m.mine.size() == m.node.cameras.size());
  m.held.resize(m.cameras.size());
  for (int c : m.mine) {
    m.detectors.push_back(MakeConfiguredDetector(m.config, m.cameras, c));
    if (m.config.pipeline.detection_budget_ms > 0) {
      DetectionScheduleOptions so;
      so.frame_budget_ms = m.config.pipeline.detection_budget_ms;
      so.max_stride = m.config.pipeline.detection_max_stride;
      m.schedules.push_back(std::make_unique<Impl::Schedule>(so));
    } else {
      m.schedules.push_back(nullptr);
    }
  }
  m.segmenters = std::make_unique<ViewSegmenters>(m.actor, m.cameras, m.mine,
                                                  m.config.pipeline.tracker.segmenter);
  studio.group.sync.queue_capacity =
      std::max(studio.group.sync.queue_capacity, m.node.frame_buffer + 2);
  CaptureLink::Handlers h;
  h.segment = [&m](const SegmentationRequest& r,
                   const std::vector<std::pair<int, std::int64_t>>& views,
                   std::uint64_t id) { m.Segment(r, views, id); };
  h.pose = [&m](std::int64_t,
                const std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>>& p,
                const std::vector<std::pair<int, std::int64_t>>& done) {
    {
      std::lock_guard<std::mutex> lock(m.pose_mutex);
      m.pose = p;
    }
    // Those frames (and older ones) will not be asked for again.
    std::lock_guard<std::mutex> lock(m.held_mutex);
    for (const auto& [c, frame_id] : done) {
      auto& q = m.held[c];
      while (!q.empty() && q.front()->meta.frame_id <= frame_id) q.pop_front();
    }
  };
  m.link = std::make_unique<CaptureLink>(*m.config.nodes, m.node, m.names, std::move(h));
  Log()->info("capture node '{}': cameras {}, fusion node at {}", m.node.name,
              fmt::join(m.node.cameras, ", "), m.config.nodes->endpoint);
}

CaptureNode::~CaptureNode() {
  // The link's threads first: a segmentation in progress finishes and sends
  // through the link, which must still be there.
  impl_->link->Stop();
  if (impl_->group) impl_->group->Stop();
  impl_->link.reset();
}

nlohmann::json CaptureNode::status() const {
  const Impl& m = *impl_;
  nlohmann::json j;
  j["node"] = m.node.name;
  j["accepted"] = m.link->accepted();
  j["clock_offset_ms"] = m.link->clock_offset_ns() * 1e-6;
  j["clock_synchronised"] = m.link->clock_synchronised();
  j["frames_sent"] = m.frames_sent.load();
  j["bytes_sent"] = m.link->bytes_sent();
  j["segmentation_requests"] = m.requests.load();
  j["views_segmented"] = m.views_segmented.load();
  j["views_not_held"] = m.views_not_held.load();
  {
    std::lock_guard<std::mutex> lock(m.held_mutex);
    j["frames_expired"] = m.expired;
  }
  nlohmann::json cams = nlohmann::json::array();
  if (m.group) {
    for (const GroupCameraState& s : m.group->status())
      cams.push_back({{"name", s.name},
                      {"status", GroupCameraStatusName(s.status)},
                      {"reconnects", s.reconnects},
                      {"delivered", s.stats.delivered}});
  }
  j["cameras"] = cams;
  return j;
}

int CaptureNode::Run(std::atomic<bool>& stop) {
  Impl& m = *impl_;
  // The fusion node first: frames before it accepts this node would be
  // dropped, and a replay at its recorded rate starts on the fusion node's
  // timeline (its epoch, on this node's clock), so that every node's views
  // of a frame arrive together.
  bool recorded = false;
  for (const CameraConfig& c : m.studio.cameras)
    recorded |= c.backend == "replay" && c.replay.pacing == ReplayPacing::kRecorded;
  auto wait_for = [&](auto done, const char* what) {
    const TimestampNs since = MonotonicNowNs();
    TimestampNs last_log = since;
    while (!stop.load() && !done()) {
      const TimestampNs now = MonotonicNowNs();
      if (now - last_log > SecondsToNs(5.0)) {
        last_log = now;
        const std::string refused = m.link->refused();
        Log()->warn(
            "capture node '{}': {} for {:.0f} s", m.node.name,
            refused.empty() ? std::string(what) : "refused by the fusion node (" + refused + ")",
            NsToSeconds(now - since));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return !stop.load();
  };
  if (!wait_for([&] { return m.link->accepted(); }, "waiting for the fusion node")) return 0;
  // A recorded-rate replay waits, opened (preloaded), with an epoch far
  // ahead until the fusion node gives the common one.
  std::shared_ptr<std::atomic<TimestampNs>> epoch;
  if (recorded) {
    epoch = std::make_shared<std::atomic<TimestampNs>>(MonotonicNowNs() +
                                                       SecondsToNs(365.0 * 24 * 3600));
    for (CameraConfig& c : m.studio.cameras) {
      c.replay.epoch = epoch;
      c.replay.skip_late = true;  // a node that joins late starts where the others are
    }
  }
  m.group = std::make_unique<CameraGroup>(MakeGroupCameras(m.studio), m.studio.group);
  for (const std::string& e : m.group->Start()) Log()->error("{}", e);
  m.link->SetReady();
  if (recorded) {
    if (!wait_for([&] { return m.link->replay_epoch_ns().has_value(); },
                  "waiting for the fusion node's replay timeline"))
      return 0;
    epoch->store(*m.link->replay_epoch_ns());
  }
  std::vector<ReplayCamera*> replays;
  for (int c = 0; c < m.group->num_cameras(); ++c) {
    if (auto* r = dynamic_cast<ReplayCamera*>(&m.group->camera(c))) replays.push_back(r);
  }
  const bool ends = m.config.replay_session && m.config.exit_at_end;
  bool finished = false, said_finished = false;
  TimestampNs finished_ns = 0, last_status = MonotonicNowNs();
  const int n = static_cast<int>(m.mine.size());
  while (!stop.load()) {
    std::optional<SyncedFrameset> fs = m.group->sync().Pop(SecondsToNs(0.05));
    const TimestampNs now = MonotonicNowNs();
    if (fs) {
      const std::int64_t frame = FramesetFrame(*fs, m.config.replay_session ? m.replay_frames : 0);
      std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>> pose;
      {
        std::lock_guard<std::mutex> lock(m.pose_mutex);
        pose = m.pose;
      }
      std::vector<std::optional<ViewDetections>> det(n);
      std::vector<int> age(n, 0);
      std::vector<double> det_ms(n, 0);
      const std::int64_t seq = fs->sequence;  // increasing, for the schedules
      tbb::parallel_for(0, n, [&](int i) {
        const FramePtr& view = fs->views[i];
        if (!view || !m.detectors[i]) return;
        Impl::Schedule* sched = m.schedules[i].get();
        if (sched && sched->last && !sched->schedule.ShouldRun(seq)) {
          // Over budget: the last detection, trusted less with its age.
          age[i] = static_cast<int>(sched->schedule.Age(seq));
          det[i] = sched->last;
          const double scale = std::pow(m.config.pipeline.stale_confidence, age[i]);
          for (double& c : det[i]->confidence) c *= scale;
          return;
        }
        const auto t0 = std::chrono::steady_clock::now();
        DetectionRequest req;
        req.camera = m.mine[i];
        req.frame = frame;
        req.image = view->image;
        if (pose) req.roi = blazepose::RoiFromWorldJoints(m.cameras[m.mine[i]], *pose);
        try {
          det[i] = ToViewDetections(m.detectors[i]->Detect(req));
        } catch (const std::exception& e) {
          Log()->warn("camera '{}' frame {}: detector failed: {}", m.names[m.mine[i]], frame,
                      e.what());
        }
        det_ms[i] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                        .count();
        if (sched) {
          sched->schedule.Report(seq, det_ms[i]);
          sched->last = det[i];
        }
      });
      for (int i = 0; i < n; ++i) {
        const FramePtr& view = fs->views[i];
        if (!view) continue;
        const int c = m.mine[i];
        {
          std::lock_guard<std::mutex> lock(m.held_mutex);
          // Frame ids restart with the camera: the old frames go.
          if (!m.held[c].empty() && view->meta.frame_id <= m.held[c].back()->meta.frame_id)
            m.held[c].clear();
          m.held[c].push_back(view);
          while (static_cast<int>(m.held[c].size()) > m.node.frame_buffer) {
            m.held[c].pop_front();
            ++m.expired;
          }
        }
        m.link->SendFrame(c, view->meta, det[i] ? &*det[i] : nullptr, age[i], view->image.cols,
                          view->image.rows, m.config.replay_session ? frame : -1);
        ++m.frames_sent;
      }
      std::lock_guard<std::mutex> lock(m.stats_mutex);
      for (int i = 0; i < n; ++i) {
        if (det_ms[i] > 0) {
          m.detect_ms_sum += det_ms[i];
          ++m.detect_count;
        }
      }
    }
    {
      // A frame nobody asked for in kHeldMaxAgeS: the fusion node lost it (or
      // this node): let it go, or a consumer-paced replay, held back by its
      // buffers, would wait for it for good.
      std::lock_guard<std::mutex> lock(m.held_mutex);
      for (auto& q : m.held) {
        while (!q.empty() && now - q.front()->meta.host_timestamp_ns > SecondsToNs(kHeldMaxAgeS)) {
          q.pop_front();
          ++m.expired;
        }
      }
    }
    if (now - last_status >= SecondsToNs(m.config.status_interval_s)) {
      last_status = now;
      std::lock_guard<std::mutex> lock(m.stats_mutex);
      Log()->info(
          "capture node '{}': {} frames sent ({:.1f} MB), {} segmentation requests "
          "({:.1f} ms each), {} views not held, {} frames expired; detection {:.1f} ms "
          "per view; clock offset {:.3f} ms{}",
          m.node.name, m.frames_sent.load(), m.link->bytes_sent() * 1e-6, m.requests.load(),
          m.requests.load() > 0 ? m.segment_ms_sum / m.requests.load() : 0.0,
          m.views_not_held.load(), m.expired,
          m.detect_count > 0 ? m.detect_ms_sum / m.detect_count : 0.0,
          m.link->clock_offset_ns() * 1e-6,
          m.link->accepted() ? "" : " (not accepted by the fusion node)");
    }
    if (ends && !replays.empty() && !fs) {
      const bool all_done = std::all_of(replays.begin(), replays.end(),
                                        [](ReplayCamera* r) { return r->finished(); });
      if (all_done && !finished) {
        m.group->sync().Flush();
        finished = true;
        finished_ns = now;
        continue;  // the flushed framesets first
      }
      if (finished) {
        // Serve the fusion node's last requests, then go.
        if (!said_finished) m.link->SetReplayFinished();
        said_finished = true;
        const TimestampNs last = std::max(m.last_request_ns.load(), finished_ns);
        if (now - last > SecondsToNs(kIdleAfterReplayS)) {
          Log()->info("capture node '{}': replay finished, {} frames sent", m.node.name,
                      m.frames_sent.load());
          break;
        }
      }
    }
  }
  m.group->Stop();
  return 0;
}

}  // namespace stagecap
