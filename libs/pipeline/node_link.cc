#include "pipeline/node_link.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>
#include <zmq.hpp>

#include "core/check.h"
#include "core/logging.h"
#include "core/version.h"
#include "pipeline/publisher.h"
#include "pipeline/subscriber.h"
#include "stagecap_node.pb.h"

namespace stagecap {

namespace pb = node::v1;

namespace {

std::shared_ptr<spdlog::logger> Log() { return GetLogger("nodes"); }

TimestampNs DefaultNow() { return MonotonicNowNs(); }

// A wake-up for a link thread blocked in zmq::poll: other threads queue a
// message and signal it.
class WakeFd {
 public:
  WakeFd() : fd_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {
    if (fd_ < 0) throw std::runtime_error("node link: cannot create an eventfd");
  }
  ~WakeFd() { close(fd_); }
  void Signal() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(fd_, &one, sizeof(one));
  }
  void Drain() const {
    std::uint64_t v;
    [[maybe_unused]] const ssize_t n = read(fd_, &v, sizeof(v));
  }
  int fd() const { return fd_; }

 private:
  int fd_;
};

// Logs at most once per interval per key (a misbehaving node sends many).
class RateLimitedLog {
 public:
  bool Due(const std::string& key, TimestampNs now, double interval_s = 5.0) {
    TimestampNs& last = last_[key];
    if (last != 0 && now - last < SecondsToNs(interval_s)) return false;
    last = now;
    return true;
  }

 private:
  std::map<std::string, TimestampNs> last_;
};

// A string from the network as logs print it (at most 64 characters).
std::string Clip(const std::string& s) { return s.size() <= 64 ? s : s.substr(0, 64) + "..."; }

pb::NodeMessage Envelope(const std::string& node) {
  pb::NodeMessage m;
  m.set_protocol_version(kNodeProtocolVersion);
  m.set_node(node);
  return m;
}

void ToProto(const PosePriorOptions& o, pb::PriorOptions* p) {
  p->set_renderer(o.renderer == PriorRenderer::kMesh ? 1 : 0);
  p->set_samples(o.samples);
  p->set_antithetic(o.antithetic);
  p->set_rotation_sigma_deg(o.rotation_sigma_deg);
  p->set_translation_sigma_m(o.translation_sigma_m);
  p->set_motion_gain(o.motion_gain);
  p->set_resolution_scale(o.resolution_scale);
  p->set_max_render_pixels(o.max_render_pixels);
  p->set_smoothing_px(o.smoothing_px);
  p->set_seed(o.seed);
}

PosePriorOptions FromProto(const pb::PriorOptions& p) {
  PosePriorOptions o;
  o.renderer = p.renderer() == 1 ? PriorRenderer::kMesh : PriorRenderer::kSogSplat;
  o.samples = p.samples();
  o.antithetic = p.antithetic();
  o.rotation_sigma_deg = p.rotation_sigma_deg();
  o.translation_sigma_m = p.translation_sigma_m();
  o.motion_gain = p.motion_gain();
  o.resolution_scale = p.resolution_scale();
  o.max_render_pixels = p.max_render_pixels();
  o.smoothing_px = p.smoothing_px();
  o.seed = p.seed();
  return o;
}

CaptureStatus FromProto(pb::CaptureStatus s) {
  switch (s) {
    case pb::CAPTURE_STATUS_INCOMPLETE:
      return CaptureStatus::kIncomplete;
    case pb::CAPTURE_STATUS_MISSING_PACKETS:
      return CaptureStatus::kMissingPackets;
    case pb::CAPTURE_STATUS_TIMEOUT:
      return CaptureStatus::kTimeout;
    default:
      return CaptureStatus::kOk;
  }
}

pb::CaptureStatus ToProto(CaptureStatus s) {
  switch (s) {
    case CaptureStatus::kIncomplete:
      return pb::CAPTURE_STATUS_INCOMPLETE;
    case CaptureStatus::kMissingPackets:
      return pb::CAPTURE_STATUS_MISSING_PACKETS;
    case CaptureStatus::kTimeout:
      return pb::CAPTURE_STATUS_TIMEOUT;
    default:
      return pb::CAPTURE_STATUS_OK;
  }
}

void ToProto(const std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>>& c,
             std::int64_t frame, pb::TrackedPose* p) {
  p->set_frame(frame);
  // (frame ids: FusionLink::SendPose)
  if (!c) return;
  for (const Eigen::Vector3d& x : *c) {
    pb::Vec3* v = p->add_canonical();
    v->set_x(x.x());
    v->set_y(x.y());
    v->set_z(x.z());
  }
}

}  // namespace

// ---------------------------------------------------------------------------

ClockOffsetEstimator::ClockOffsetEstimator(int window, TimestampNs jump_ns)
    : window_(window), jump_ns_(jump_ns) {
  STAGECAP_CHECK(window >= 1 && jump_ns > 0);
}

bool ClockOffsetEstimator::AddSample(TimestampNs t0, TimestampNs t1, TimestampNs t2,
                                     TimestampNs t3) {
  const TimestampNs offset = ((t1 - t0) + (t2 - t3)) / 2;
  const TimestampNs delay = (t3 - t0) - (t2 - t1);
  if (delay < 0) return false;  // inconsistent (a reply to another request): no sample
  bool jumped = false;
  if (valid() && std::llabs(offset - offset_ns()) > jump_ns_ && delay / 2 < jump_ns_) {
    samples_.clear();  // the old samples describe the clock before the jump
    ++jumps_;
    jumped = true;
  }
  samples_.push_back({offset, delay});
  if (static_cast<int>(samples_.size()) > window_) samples_.erase(samples_.begin());
  return jumped;
}

TimestampNs ClockOffsetEstimator::offset_ns() const {
  if (samples_.empty()) return 0;
  return std::min_element(samples_.begin(), samples_.end(),
                          [](const Sample& a, const Sample& b) { return a.delay < b.delay; })
      ->offset;
}

TimestampNs ClockOffsetEstimator::delay_ns() const {
  if (samples_.empty()) return 0;
  return std::min_element(samples_.begin(), samples_.end(),
                          [](const Sample& a, const Sample& b) { return a.delay < b.delay; })
      ->delay;
}

nlohmann::json NodeLinkStatus::ToJson() const {
  return {{"name", name},
          {"cameras", cameras},
          {"connected", connected},
          {"last_seen_s", last_seen_s},
          {"replay_finished", replay_finished},
          {"clock_offset_ms", clock_offset_ns * 1e-6},
          {"clock_synchronised", clock_synchronised},
          {"frames", frames},
          {"frame_bytes", frame_bytes},
          {"segments", segments},
          {"segment_bytes", segment_bytes},
          {"bytes_to_node", bytes_to_node},
          {"segments_late", segments_late},
          {"segments_missing", segments_missing},
          {"dropped", dropped},
          {"rejoins", rejoins}};
}

// ---------------------------------------------------------------------------
// FusionLink

struct FusionLink::Impl {
  NodesConfig config;
  std::vector<std::string> cameras;
  Clock clock;
  zmq::context_t context{1};
  zmq::socket_t router{context, zmq::socket_type::router};
  std::string endpoint;
  WakeFd wake;
  std::atomic<bool> stopping{false};
  std::thread thread;

  struct Node {
    CaptureNodeConfig config;
    bool accepted = false, lost = false, ready = false;
    std::vector<bool> hosts;  // per studio camera: its last Hello listed it
    TimestampNs last_seen_ns = -1;
    NodeLinkStatus status;
  };
  mutable std::mutex mutex;
  std::vector<Node> nodes;
  std::vector<int> owner;  // camera -> node index
  std::vector<FrameHandler> handlers;
  // Held while a camera's handler runs: SetFrameHandler returns only when no
  // call is in flight (a camera stopping must not get a frame meanwhile).
  std::vector<std::unique_ptr<std::mutex>> delivering_to;
  std::vector<TimestampNs> last_frame_ns;  // per camera, its last ViewFrame (-1: none)
  // Before StartDelivery every frame waits here (in arrival order, at most
  // kPendingKept per camera), so that the cameras' first frames reach the
  // synchronizer together once they have all started: a consumer-paced
  // replay sends each frame once.
  bool delivering = false;
  std::deque<RemoteViewFrame> pending;
  static constexpr size_t kPendingKept = 64;
  std::vector<std::deque<std::pair<std::int64_t, std::optional<ViewDetections>>>> detections;
  static constexpr size_t kDetectionsKept = 64;
  std::deque<std::pair<std::string, std::string>> outbox;  // routing id, bytes
  RateLimitedLog rate;

  // The segmentation round in progress (Segment waits for it).
  struct Round {
    std::uint64_t id = 0;
    std::vector<ViewSegment>* out = nullptr;
    std::vector<std::int64_t> frame_ids;
    std::vector<bool> expected, answered;
    int remaining = 0;
  };
  std::optional<Round> round;
  std::condition_variable round_done;
  std::uint64_t next_request = 1;
  bool offer_epoch = false;
  TimestampNs replay_epoch_ns = 0;  // fusion clock; 0 until the nodes are ready
  TimestampNs first_ready_ns = 0;
  static constexpr double kEpochWaitS = 10;

  TimestampNs Now() const { return clock(); }

  int CameraIndex(const std::string& name) const {
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (cameras[c] == name) return static_cast<int>(c);
    }
    return -1;
  }
  int NodeIndex(const std::string& name) const {
    for (size_t n = 0; n < nodes.size(); ++n) {
      if (nodes[n].config.name == name) return static_cast<int>(n);
    }
    return -1;
  }

  void QueueLocked(const std::string& to, const pb::NodeMessage& m) {
    outbox.emplace_back(to, m.SerializeAsString());
    const int n = NodeIndex(to);
    if (n >= 0)
      nodes[n].status.bytes_to_node += static_cast<std::int64_t>(outbox.back().second.size());
    wake.Signal();
  }

  // A refused message: counted for its node (if known), logged (rate-limited).
  // `key` (what kind of drop) is combined with the sender's node index, never
  // with a string from the network: the rate limiter's keys stay bounded.
  void DropLocked(int node, const std::string& key, const std::string& what) {
    if (node >= 0) ++nodes[node].status.dropped;
    if (rate.Due(fmt::format("{}:{}", key, node), Now())) Log()->warn("{}", what);
  }

  void Refuse(const std::string& to, const std::string& reason) {
    pb::NodeMessage m = Envelope("fusion");
    pb::HelloReply* r = m.mutable_hello_reply();
    r->set_accepted(false);
    r->set_reason(reason);
    r->set_protocol_version(kNodeProtocolVersion);
    QueueLocked(to, m);
  }

  void Handle(const std::string& from, const zmq::message_t& body, TimestampNs received_ns) {
    pb::NodeMessage m;
    std::unique_lock<std::mutex> lock(mutex);
    const int sender = NodeIndex(from);
    if (!m.ParseFromArray(body.data(), static_cast<int>(body.size()))) {
      DropLocked(sender, "malformed",
                 fmt::format("node link: a malformed message ({} bytes) from '{}': dropped",
                             body.size(), Clip(from)));
      return;
    }
    if (m.protocol_version() != kNodeProtocolVersion) {
      const std::string why =
          fmt::format("capture node '{}' speaks node protocol version {}, this fusion node {}",
                      Clip(from), m.protocol_version(), kNodeProtocolVersion);
      DropLocked(sender, "version", why + ": refused, its messages dropped");
      if (m.has_hello()) Refuse(from, why);
      return;
    }
    if (sender < 0 || m.node() != from) {
      const std::string why = fmt::format(
          "unknown capture node '{}'{} (not in the studio config's nodes.capture)", Clip(from),
          m.node() != from ? fmt::format(" (calling itself '{}')", Clip(m.node())) : "");
      DropLocked(-1, "unknown", why + ": refused");
      if (m.has_hello()) Refuse(from, why);
      return;
    }
    Node& node = nodes[sender];
    if (m.has_hello()) return HandleHello(sender, m.hello(), received_ns);
    if (!node.accepted) {
      DropLocked(sender, "unaccepted",
                 fmt::format("capture node '{}': a message before it was accepted (Hello): "
                             "dropped",
                             from));
      // It thinks it is accepted (this fusion node restarted, or lost it):
      // it says Hello again.
      Refuse(from, "not accepted (yet): say Hello");
      return;
    }
    node.last_seen_ns = received_ns;
    if (m.has_clock_request()) {
      pb::NodeMessage r = Envelope("fusion");
      r.mutable_clock_reply()->set_t0_ns(m.clock_request().t0_ns());
      r.mutable_clock_reply()->set_t1_ns(received_ns);
      r.mutable_clock_reply()->set_t2_ns(Now());
      QueueLocked(from, r);
    } else if (m.has_view_frame()) {
      HandleFrame(sender, m.view_frame(), body.size(), received_ns, lock);
    } else if (m.has_view_segment()) {
      HandleSegment(sender, m.view_segment(), body.size());
    } else {
      DropLocked(sender, "unexpected",
                 fmt::format("capture node '{}': a message this fusion node does not take "
                             "(body {}): dropped",
                             from, static_cast<int>(m.body_case())));
    }
  }

  void HandleHello(int n, const pb::Hello& h, TimestampNs received_ns) {
    Node& node = nodes[n];
    const std::string& name = node.config.name;
    for (const std::string& cam : h.cameras()) {
      const int c = CameraIndex(cam);
      std::string why;
      if (c < 0) {
        why = fmt::format(
            "capture node '{}' claims camera '{}', which the studio config does "
            "not have",
            name, cam);
      } else if (owner[c] != n) {
        why = fmt::format(
            "capture node '{}' claims camera '{}', which the studio config gives "
            "to node '{}'",
            name, cam, nodes[owner[c]].config.name);
      }
      if (!why.empty()) {
        DropLocked(n, "claim", why + ": refused");
        node.accepted = false;
        Refuse(name, why);
        return;
      }
    }
    const bool first = !node.accepted;
    node.accepted = true;
    node.hosts.assign(cameras.size(), false);
    for (const std::string& cam : h.cameras()) node.hosts[CameraIndex(cam)] = true;
    node.last_seen_ns = received_ns;
    node.status.replay_finished = h.replay_finished();
    if (first) {
      if (node.lost) {
        ++node.status.rejoins;
        Log()->info("capture node '{}' rejoined (cameras {})", name,
                    fmt::join(node.config.cameras, ", "));
      } else {
        Log()->info("capture node '{}' connected (cameras {}, stagecap {})", name,
                    fmt::join(node.config.cameras, ", "), Clip(h.stagecap_version()));
      }
      node.lost = false;
      for (const std::string& cam : node.config.cameras) {
        if (std::find(h.cameras().begin(), h.cameras().end(), cam) == h.cameras().end())
          Log()->warn("capture node '{}' does not host camera '{}': its views stay missing", name,
                      cam);
      }
    }
    node.ready = h.ready();
    if (offer_epoch && replay_epoch_ns == 0 && node.ready) {
      const TimestampNs now = Now();
      if (first_ready_ns == 0) first_ready_ns = now;
      const bool all = std::all_of(nodes.begin(), nodes.end(),
                                   [](const Node& x) { return x.accepted && x.ready; });
      if (all || now - first_ready_ns > SecondsToNs(kEpochWaitS)) {
        replay_epoch_ns = now + SecondsToNs(0.5);
        Log()->info("replay timeline: frame 0 due in 0.5 s on every node{}",
                    all ? "" : " (not every node is ready)");
      }
    }
    pb::NodeMessage r = Envelope("fusion");
    r.mutable_hello_reply()->set_accepted(true);
    r.mutable_hello_reply()->set_protocol_version(kNodeProtocolVersion);
    r.mutable_hello_reply()->set_replay_epoch_ns(replay_epoch_ns);
    QueueLocked(name, r);
  }

  void HandleFrame(int n, const pb::ViewFrame& f, size_t bytes, TimestampNs received_ns,
                   std::unique_lock<std::mutex>& lock) {
    Node& node = nodes[n];
    const std::string& name = node.config.name;
    const int c = CameraIndex(f.camera());
    if (c < 0) {
      return DropLocked(n, "camera",
                        fmt::format("capture node '{}': a frame of unknown camera '{}': dropped",
                                    name, Clip(f.camera())));
    }
    if (owner[c] != n) {
      return DropLocked(n, "foreign",
                        fmt::format("capture node '{}': a frame of camera '{}', which belongs to "
                                    "node '{}': dropped",
                                    name, Clip(f.camera()), nodes[owner[c]].config.name));
    }
    RemoteViewFrame r;
    r.camera = c;
    r.meta.camera = c;
    r.meta.frame_id = f.frame_id();
    r.meta.device_timestamp_ns = f.device_timestamp_ns();
    r.meta.status = FromProto(f.status());
    r.session_frame = f.session_frame();
    r.message_bytes = bytes;
    node.status.clock_offset_ns = f.clock_offset_ns();
    node.status.clock_synchronised = f.clock_synchronised();
    constexpr TimestampNs kMaxTime = TimestampNs{1} << 60;  // 36 years of ns
    if (std::llabs(f.host_timestamp_ns()) > kMaxTime ||
        std::llabs(f.clock_offset_ns()) > kMaxTime ||
        std::llabs(f.device_timestamp_ns()) > kMaxTime) {
      return DropLocked(n, "time",
                        fmt::format("capture node '{}': camera '{}' frame {}: timestamps out of "
                                    "range: dropped",
                                    name, Clip(f.camera()), f.frame_id()));
    }
    if (f.clock_synchronised()) {
      r.meta.host_timestamp_ns = f.host_timestamp_ns() + f.clock_offset_ns();
      const double error_ms = (r.meta.host_timestamp_ns - received_ns) * 1e-6;
      if (error_ms > kMaxClockErrorMs || error_ms < -kMaxFrameAgeMs) {
        return DropLocked(
            n, "clock:" + name,
            fmt::format("capture node '{}': camera '{}' frame {} is stamped {:.0f} ms {} the "
                        "fusion clock (its clock jumped, or the offset is stale): dropped",
                        name, Clip(f.camera()), f.frame_id(), std::abs(error_ms),
                        error_ms > 0 ? "ahead of" : "behind"));
      }
    } else {
      r.meta.host_timestamp_ns = received_ns;  // until its clock is synchronised
    }
    if (f.detected()) {
      ViewDetections d;
      for (const pb::Joint2D& j : f.detections()) {
        if (j.joint() >= static_cast<unsigned>(kNumCanonicalJoints) || !std::isfinite(j.u()) ||
            !std::isfinite(j.v()) || !(j.confidence() > 0 && j.confidence() <= 1)) {
          return DropLocked(n, "det:" + name,
                            fmt::format("capture node '{}': camera '{}' frame {}: a detection "
                                        "with joint {} at ({}, {}) confidence {}: dropped",
                                        name, Clip(f.camera()), f.frame_id(), j.joint(), j.u(),
                                        j.v(), j.confidence()));
        }
        d.uv[j.joint()] = Eigen::Vector2d(j.u(), j.v());
        d.confidence[j.joint()] = j.confidence();
      }
      r.detections = d;
      r.detection_age = f.detection_age();
    }
    last_frame_ns[c] = received_ns;
    auto& kept = detections[c];
    // Frame ids restart with the camera (a node or camera restarted): the
    // old ones' detections would answer for the new frames.
    if (!kept.empty() && f.frame_id() <= kept.back().first) kept.clear();
    kept.emplace_back(f.frame_id(), r.detections);
    while (kept.size() > kDetectionsKept) kept.pop_front();
    ++node.status.frames;
    node.status.frame_bytes += static_cast<std::int64_t>(bytes);
    if (!delivering) {
      pending.push_back(r);
      if (pending.size() > kPendingKept * cameras.size()) pending.pop_front();
      return;
    }
    lock.unlock();  // the handler pushes into the synchronizer
    std::lock_guard<std::mutex> deliver(*delivering_to[c]);
    // None: the camera is stopped (lost), as a live one it drops the frame.
    if (handlers[c]) handlers[c](r);
  }

  void HandleSegment(int n, const pb::ViewSegment& s, size_t bytes) {
    Node& node = nodes[n];
    const int c = CameraIndex(s.camera());
    if (c >= 0 && owner[c] != n) {
      return DropLocked(
          n, "segment owner",
          fmt::format("capture node '{}': a segmentation of camera '{}', which "
                      "belongs to node '{}': dropped",
                      node.config.name, Clip(s.camera()), nodes[owner[c]].config.name));
    }
    if (!round || round->id != s.request() || c < 0 || !round->expected[c] || round->answered[c] ||
        round->frame_ids[c] != s.frame_id()) {
      ++node.status.segments_late;
      return;
    }
    ViewSegment& out = (*round->out)[c];
    out.has_image = s.has_image();
    if (s.has_image()) {
      out.roi = cv::Rect(s.roi_x(), s.roi_y(), s.roi_width(), s.roi_height());
      const std::vector<unsigned char> png(s.labels_png().begin(), s.labels_png().end());
      if (!DecodeRoiLabels(png, cv::Size(s.labels_width(), s.labels_height()), out.roi,
                           &out.labels)) {
        out = ViewSegment{};
        DropLocked(
            n, "labels:" + node.config.name,
            fmt::format("capture node '{}': camera '{}' frame {}: malformed labels ({} x "
                        "{}, roi {} x {} at {}, {}): the view is missing this round",
                        node.config.name, Clip(s.camera()), s.frame_id(), s.labels_width(),
                        s.labels_height(), s.roi_width(), s.roi_height(), s.roi_x(), s.roi_y()));
      } else {
        out.quality.area.assign(s.area().begin(), s.area().end());
        out.quality.area_change.assign(s.area_change().begin(), s.area_change().end());
        out.quality.prior_iou = s.prior_iou();
        out.quality.energy_per_pixel = s.energy_per_pixel();
        out.open_pixels = s.open_pixels();
        out.free_pixels = s.free_pixels();
        out.ms = s.segmentation_ms();
      }
    }
    ++node.status.segments;
    node.status.segment_bytes += static_cast<std::int64_t>(bytes);
    round->answered[c] = true;
    if (--round->remaining == 0) round_done.notify_all();
  }

  void CheckLivenessLocked(TimestampNs now) {
    for (Node& node : nodes) {
      if (!node.accepted || now - node.last_seen_ns <= SecondsToNs(config.node_timeout_s)) continue;
      node.accepted = false;
      node.lost = true;
      Log()->warn(
          "capture node '{}': nothing for {:.1f} s: lost (cameras {} missing until it "
          "rejoins)",
          node.config.name, NsToSeconds(now - node.last_seen_ns),
          fmt::join(node.config.cameras, ", "));
    }
  }

  void Loop() {
    while (!stopping.load()) {
      zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0},
                                 {nullptr, wake.fd(), ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 2, std::chrono::milliseconds(100));
      } catch (const zmq::error_t& e) {
        if (e.num() == ETERM) return;
        continue;
      }
      if (items[1].revents & ZMQ_POLLIN) wake.Drain();
      std::deque<std::pair<std::string, std::string>> out;
      {
        std::lock_guard<std::mutex> lock(mutex);
        out.swap(outbox);
      }
      for (auto& [to, bytes] : out) {
        try {
          router.send(zmq::buffer(to), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
          router.send(zmq::buffer(bytes), zmq::send_flags::dontwait);
        } catch (const zmq::error_t&) {
          // A node that went away: ROUTER drops what it cannot route.
        }
      }
      while (true) {
        zmq::message_t id, body;
        if (!router.recv(id, zmq::recv_flags::dontwait)) break;
        const TimestampNs received = Now();
        if (!id.more() || !router.recv(body, zmq::recv_flags::dontwait)) continue;
        while (body.more()) {  // not ours: a single-frame protocol
          zmq::message_t extra;
          if (!router.recv(extra, zmq::recv_flags::dontwait)) break;
          body.rebuild(0);
        }
        try {
          Handle(id.to_string(), body, received);
        } catch (const std::exception& e) {
          Log()->error("node link: a message from '{}' failed: {}", id.to_string(), e.what());
        }
      }
      std::lock_guard<std::mutex> lock(mutex);
      CheckLivenessLocked(Now());
    }
  }
};

FusionLink::FusionLink(const NodesConfig& nodes, std::vector<std::string> cameras,
                       bool replay_epoch, Clock clock)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.offer_epoch = replay_epoch;
  m.config = nodes;
  m.cameras = std::move(cameras);
  m.clock = clock ? std::move(clock) : Clock(DefaultNow);
  m.owner.assign(m.cameras.size(), -1);
  m.handlers.resize(m.cameras.size());
  for (size_t c = 0; c < m.cameras.size(); ++c)
    m.delivering_to.push_back(std::make_unique<std::mutex>());
  m.last_frame_ns.assign(m.cameras.size(), -1);
  m.detections.resize(m.cameras.size());
  for (const CaptureNodeConfig& n : nodes.capture) {
    Impl::Node node;
    node.config = n;
    node.status.name = n.name;
    node.status.cameras = n.cameras;
    m.nodes.push_back(node);
    for (const std::string& cam : n.cameras) {
      const int c = m.CameraIndex(cam);
      if (c >= 0) m.owner[c] = static_cast<int>(m.nodes.size()) - 1;
    }
  }
  for (size_t c = 0; c < m.cameras.size(); ++c) {
    if (m.owner[c] < 0)
      throw std::runtime_error(fmt::format("camera '{}' is on no capture node", m.cameras[c]));
  }
  try {
    m.router.set(zmq::sockopt::linger, 0);
    m.router.set(zmq::sockopt::router_handover, 1);  // a restarted node takes its name back
    m.router.set(zmq::sockopt::sndhwm, 1000);
    m.router.set(zmq::sockopt::rcvhwm, 1000);
    m.router.set(zmq::sockopt::maxmsgsize, kMaxMessageBytes);  // a larger one drops its peer
    if (!nodes.curve_secret_key.empty()) {
      if (!zmq_has("curve")) throw std::runtime_error("this libzmq was built without CURVE");
      m.router.set(zmq::sockopt::curve_server, 1);
      m.router.set(zmq::sockopt::curve_secretkey, nodes.curve_secret_key);
    } else if (!IsLocalEndpoint(nodes.endpoint)) {
      throw std::runtime_error("not a loopback address: the node link needs CURVE keys");
    }
    m.router.bind(nodes.endpoint);
    m.endpoint = m.router.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(
        fmt::format("nodes.fusion.endpoint '{}': {}", nodes.endpoint, e.what()));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(
        fmt::format("nodes.fusion.endpoint '{}': {}", nodes.endpoint, e.what()));
  }
  Log()->info("fusion node: waiting for {} capture nodes on {}", m.nodes.size(), m.endpoint);
  m.thread = std::thread([&m] { m.Loop(); });
}

FusionLink::~FusionLink() {
  impl_->stopping = true;
  impl_->wake.Signal();
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::string FusionLink::bound_endpoint() const { return impl_->endpoint; }

void FusionLink::SetFrameHandler(int camera, FrameHandler handler) {
  std::lock_guard<std::mutex> deliver(*impl_->delivering_to.at(camera));
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->handlers.at(camera) = std::move(handler);
}

void FusionLink::StartDelivery() {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  // What came meanwhile joins the queue until it is empty; then the link
  // thread delivers.
  while (!m.pending.empty()) {
    std::deque<RemoteViewFrame> waiting;
    waiting.swap(m.pending);
    lock.unlock();
    for (const RemoteViewFrame& f : waiting) {
      std::lock_guard<std::mutex> deliver(*m.delivering_to[f.camera]);
      FrameHandler h;
      {
        std::lock_guard<std::mutex> l(m.mutex);
        h = m.handlers[f.camera];
      }
      if (h) h(f);
    }
    lock.lock();
  }
  m.delivering = true;
}

bool FusionLink::Connected(int camera) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const Impl::Node& n = impl_->nodes[impl_->owner.at(camera)];
  return n.accepted && n.hosts[camera];
}

TimestampNs FusionLink::Now() const { return impl_->Now(); }

bool FusionLink::Streaming(int camera, double within_s) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const TimestampNs last = impl_->last_frame_ns.at(camera);
  const Impl::Node& n = impl_->nodes[impl_->owner.at(camera)];
  return n.accepted && n.hosts[camera] && last >= 0 && impl_->Now() - last <= SecondsToNs(within_s);
}

TimestampNs FusionLink::LastFrameNs(int camera) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->last_frame_ns.at(camera);
}

const std::string& FusionLink::OwnerOf(int camera) const {
  return impl_->nodes[impl_->owner.at(camera)].config.name;
}

std::optional<ViewDetections> FusionLink::Detections(int camera, std::int64_t frame_id) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const auto& kept = impl_->detections.at(camera);
  for (auto it = kept.rbegin(); it != kept.rend(); ++it) {
    if (it->first == frame_id) return it->second;
  }
  return std::nullopt;
}

void FusionLink::Segment(const SegmentationRequest& request,
                         const std::vector<std::int64_t>& frame_ids,
                         std::vector<ViewSegment>* out) {
  Impl& m = *impl_;
  const int V = static_cast<int>(m.cameras.size());
  STAGECAP_CHECK(static_cast<int>(frame_ids.size()) == V);
  out->assign(V, ViewSegment{});
  std::unique_lock<std::mutex> lock(m.mutex);
  Impl::Round r;
  r.id = m.next_request++;
  r.out = out;
  r.frame_ids = frame_ids;
  r.expected.assign(V, false);
  r.answered.assign(V, false);
  std::vector<pb::NodeMessage> requests(m.nodes.size());
  for (int c = 0; c < V; ++c) {
    const int n = m.owner[c];
    if (frame_ids[c] < 0 || !m.nodes[n].accepted || !m.nodes[n].hosts[c]) continue;
    pb::SegmentRequest* q = requests[n].mutable_segment_request();
    pb::ViewRef* v = q->add_views();
    v->set_camera(m.cameras[c]);
    v->set_frame_id(frame_ids[c]);
    r.expected[c] = true;
    ++r.remaining;
  }
  if (r.remaining == 0) return;
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    if (requests[n].segment_request().views_size() == 0) continue;
    pb::NodeMessage msg = Envelope("fusion");
    pb::SegmentRequest* q = msg.mutable_segment_request();
    q->Swap(requests[n].mutable_segment_request());
    q->set_request(r.id);
    q->set_epoch(request.epoch);
    q->set_tracker_frame(request.frame);
    q->set_round(request.round);
    const int dofs = request.sample_dofs.empty() ? 0 : request.sample_dofs[0].size();
    q->set_num_dofs(dofs);
    q->mutable_sample_dofs()->Reserve(static_cast<int>(request.sample_dofs.size()) * dofs);
    for (const Eigen::VectorXd& s : request.sample_dofs) {
      STAGECAP_CHECK(s.size() == dofs);
      for (int d = 0; d < dofs; ++d) q->add_sample_dofs(s(d));
    }
    ToProto(request.prior, q->mutable_prior());
    q->set_coarse_levels(request.coarse_levels);
    m.QueueLocked(m.nodes[n].config.name, msg);
  }
  m.round = std::move(r);
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::microseconds(static_cast<std::int64_t>(1000 * m.config.segment_timeout_ms));
  m.round_done.wait_until(lock, deadline, [&] { return m.round->remaining == 0; });
  for (int c = 0; c < V; ++c) {
    if (m.round->expected[c] && !m.round->answered[c]) {
      ++m.nodes[m.owner[c]].status.segments_missing;
      Log()->debug("camera '{}' frame {}: no segmentation from node '{}' in {:.0f} ms",
                   m.cameras[c], frame_ids[c], m.nodes[m.owner[c]].config.name,
                   m.config.segment_timeout_ms);
    }
  }
  m.round.reset();
}

void FusionLink::SendPose(
    std::int64_t frame,
    const std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>>& canonical,
    const std::vector<std::int64_t>& frame_ids) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (size_t n = 0; n < impl_->nodes.size(); ++n) {
    const Impl::Node& node = impl_->nodes[n];
    if (!node.accepted) continue;
    pb::NodeMessage msg = Envelope("fusion");
    pb::TrackedPose* p = msg.mutable_tracked_pose();
    ToProto(canonical, frame, p);
    for (size_t c = 0; c < frame_ids.size() && c < impl_->cameras.size(); ++c) {
      if (frame_ids[c] < 0 || impl_->owner[c] != static_cast<int>(n)) continue;
      pb::ViewRef* v = p->add_done();
      v->set_camera(impl_->cameras[c]);
      v->set_frame_id(frame_ids[c]);
    }
    impl_->QueueLocked(node.config.name, msg);
  }
}

bool FusionLink::AllReplaysFinished() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return std::all_of(impl_->nodes.begin(), impl_->nodes.end(),
                     [](const Impl::Node& n) { return n.status.replay_finished; });
}

std::vector<NodeLinkStatus> FusionLink::status() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<NodeLinkStatus> out;
  const TimestampNs now = impl_->Now();
  for (const Impl::Node& n : impl_->nodes) {
    NodeLinkStatus s = n.status;
    s.connected = n.accepted;
    s.last_seen_s = n.last_seen_ns < 0 ? -1 : NsToSeconds(now - n.last_seen_ns);
    out.push_back(s);
  }
  return out;
}

void FusionLink::HandleMessage(const std::string& from, const void* data, size_t size) {
  zmq::message_t body(data, size);
  try {
    impl_->Handle(from, body, impl_->Now());
  } catch (const std::exception& e) {
    Log()->error("node link: a message from '{}' failed: {}", from, e.what());
  }
}

// ---------------------------------------------------------------------------
// CaptureLink

struct CaptureLink::Impl {
  NodesConfig config;
  CaptureNodeConfig node;
  std::vector<std::string> cameras;
  Handlers handlers;
  Clock clock;
  zmq::context_t context{1};
  zmq::socket_t dealer{context, zmq::socket_type::dealer};
  WakeFd wake;
  std::atomic<bool> stopping{false};
  std::thread thread, worker;

  mutable std::mutex mutex;
  std::deque<std::string> outbox;
  ClockOffsetEstimator clock_offset;
  bool accepted = false, replay_finished = false, ready = false;
  std::string refused;
  TimestampNs replay_epoch_ns = 0;  // fusion clock
  std::atomic<std::int64_t> bytes_sent{0};

  // SegmentRequests for the worker thread, in order.
  struct Job {
    SegmentationRequest request;
    std::vector<std::pair<int, std::int64_t>> views;
    std::uint64_t id = 0;
  };
  std::mutex jobs_mutex;
  std::condition_variable jobs_ready;
  std::deque<Job> jobs;
  std::int64_t stale_jobs = 0;  // requests skipped for a newer one

  TimestampNs Now() const { return clock(); }
  int CameraIndex(const std::string& name) const {
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (cameras[c] == name) return static_cast<int>(c);
    }
    return -1;
  }

  void Queue(const pb::NodeMessage& m) {
    std::string bytes = m.SerializeAsString();
    {
      std::lock_guard<std::mutex> lock(mutex);
      outbox.push_back(std::move(bytes));
    }
    wake.Signal();
  }

  void SendHello() {
    pb::NodeMessage m = Envelope(node.name);
    pb::Hello* h = m.mutable_hello();
    h->set_protocol_version(kNodeProtocolVersion);
    h->set_node(node.name);
    for (const std::string& c : node.cameras) h->add_cameras(c);
    h->set_stagecap_version(kVersion);
    h->set_sent_ns(Now());
    {
      std::lock_guard<std::mutex> lock(mutex);
      h->set_replay_finished(replay_finished);
      h->set_ready(ready);
    }
    Queue(m);
  }

  void Handle(const zmq::message_t& body) {
    pb::NodeMessage m;
    if (!m.ParseFromArray(body.data(), static_cast<int>(body.size()))) {
      Log()->warn(
          "capture node '{}': a malformed message ({} bytes) from the fusion node: "
          "dropped",
          node.name, body.size());
      return;
    }
    if (m.protocol_version() != kNodeProtocolVersion) {
      Log()->warn(
          "capture node '{}': the fusion node speaks node protocol version {}, this node "
          "{}: message dropped",
          node.name, m.protocol_version(), kNodeProtocolVersion);
      return;
    }
    if (m.has_hello_reply()) {
      std::lock_guard<std::mutex> lock(mutex);
      const bool was = accepted;
      accepted = m.hello_reply().accepted();
      replay_epoch_ns = m.hello_reply().replay_epoch_ns();
      if (!accepted && refused != m.hello_reply().reason()) {
        refused = m.hello_reply().reason();
        Log()->error("capture node '{}': the fusion node refused it: {}", node.name, refused);
      }
      if (accepted && !was) {
        refused.clear();
        Log()->info("capture node '{}': accepted by the fusion node", node.name);
      }
    } else if (m.has_clock_reply()) {
      const pb::ClockReply& r = m.clock_reply();
      std::lock_guard<std::mutex> lock(mutex);
      const TimestampNs before = clock_offset.offset_ns();
      if (clock_offset.AddSample(r.t0_ns(), r.t1_ns(), r.t2_ns(), Now())) {
        Log()->warn(
            "capture node '{}': its clock jumped {:.1f} ms against the fusion node's: "
            "offset estimated again",
            node.name, (clock_offset.offset_ns() - before) * 1e-6);
      }
    } else if (m.has_segment_request()) {
      const pb::SegmentRequest& q = m.segment_request();
      Job job;
      job.id = q.request();
      job.request.epoch = q.epoch();
      job.request.frame = q.tracker_frame();
      job.request.round = q.round();
      job.request.prior = FromProto(q.prior());
      job.request.coarse_levels = q.coarse_levels();
      const int dofs = q.num_dofs();
      if (dofs <= 0 || q.sample_dofs_size() % dofs != 0) {
        Log()->warn(
            "capture node '{}': a segmentation request with {} values for {} DOFs: "
            "dropped",
            node.name, q.sample_dofs_size(), dofs);
        return;
      }
      for (int s = 0; s < q.sample_dofs_size() / dofs; ++s) {
        Eigen::VectorXd x(dofs);
        for (int d = 0; d < dofs; ++d) x(d) = q.sample_dofs(s * dofs + d);
        job.request.sample_dofs.push_back(x);
      }
      for (const pb::ViewRef& v : q.views()) {
        const int c = CameraIndex(v.camera());
        if (c < 0 || std::find(node.cameras.begin(), node.cameras.end(), Clip(v.camera())) ==
                         node.cameras.end()) {
          Log()->warn(
              "capture node '{}': asked to segment camera '{}', which it does not host: "
              "ignored",
              node.name, Clip(v.camera()));
          continue;
        }
        job.views.emplace_back(c, v.frame_id());
      }
      {
        std::lock_guard<std::mutex> lock(jobs_mutex);
        jobs.push_back(std::move(job));
      }
      jobs_ready.notify_one();
    } else if (m.has_tracked_pose()) {
      const pb::TrackedPose& p = m.tracked_pose();
      std::optional<std::array<Eigen::Vector3d, kNumCanonicalJoints>> c;
      if (p.canonical_size() == kNumCanonicalJoints) {
        c.emplace();
        for (int k = 0; k < kNumCanonicalJoints; ++k)
          (*c)[k] = Eigen::Vector3d(p.canonical(k).x(), p.canonical(k).y(), p.canonical(k).z());
        if (!c->front().allFinite() ||
            !std::all_of(c->begin(), c->end(), [](const Eigen::Vector3d& x) {
              return x.allFinite() && x.cwiseAbs().maxCoeff() < 1e4;
            }))
          c.reset();  // no crop from a pose that is not one
      }
      std::vector<std::pair<int, std::int64_t>> done;
      for (const pb::ViewRef& v : p.done()) {
        const int k = CameraIndex(v.camera());
        if (k >= 0) done.emplace_back(k, v.frame_id());
      }
      if (handlers.pose) handlers.pose(p.frame(), c, done);
    }
  }

  void Loop() {
    TimestampNs next_hello = 0, next_clock = 0;
    while (!stopping.load()) {
      const TimestampNs now = Now();
      bool is_accepted;
      {
        std::lock_guard<std::mutex> lock(mutex);
        is_accepted = accepted;
      }
      if (now >= next_hello) {
        SendHello();
        // Every second as the heartbeat; every 200 ms until accepted (a
        // Hello sent before the connection is up is lost: ZMQ_IMMEDIATE).
        next_hello = now + SecondsToNs(is_accepted ? 1.0 : 0.2);
      }
      if (is_accepted && now >= next_clock) {
        pb::NodeMessage m = Envelope(node.name);
        m.mutable_clock_request()->set_t0_ns(Now());
        Queue(m);
        next_clock = now + SecondsToNs(0.25);
      }
      zmq::pollitem_t items[] = {{dealer.handle(), 0, ZMQ_POLLIN, 0},
                                 {nullptr, wake.fd(), ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 2, std::chrono::milliseconds(50));
      } catch (const zmq::error_t& e) {
        if (e.num() == ETERM) return;
        continue;
      }
      if (items[1].revents & ZMQ_POLLIN) wake.Drain();
      std::deque<std::string> out;
      {
        std::lock_guard<std::mutex> lock(mutex);
        out.swap(outbox);
      }
      for (const std::string& bytes : out) {
        try {
          // Not connected (immediate): dropped here, as a camera's frame
          // would be with nobody to take it.
          if (dealer.send(zmq::buffer(bytes), zmq::send_flags::dontwait))
            bytes_sent += static_cast<std::int64_t>(bytes.size());
        } catch (const zmq::error_t&) {
        }
      }
      while (true) {
        zmq::message_t body;
        if (!dealer.recv(body, zmq::recv_flags::dontwait)) break;
        try {
          Handle(body);
        } catch (const std::exception& e) {
          Log()->error("capture node '{}': a message from the fusion node failed: {}", node.name,
                       e.what());
        }
      }
    }
  }

  void Work() {
    while (true) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(jobs_mutex);
        jobs_ready.wait(lock, [&] { return stopping.load() || !jobs.empty(); });
        if (stopping.load()) return;
        // The fusion node has one round outstanding: older requests have
        // timed out there, answering them would only delay this one.
        job = std::move(jobs.back());
        stale_jobs += static_cast<std::int64_t>(jobs.size()) - 1;
        jobs.clear();
      }
      try {
        if (handlers.segment) handlers.segment(job.request, job.views, job.id);
      } catch (const std::exception& e) {
        Log()->error("capture node '{}': segmentation request {} failed: {}", node.name, job.id,
                     e.what());
      }
    }
  }
};

CaptureLink::CaptureLink(const NodesConfig& nodes, const CaptureNodeConfig& node,
                         std::vector<std::string> cameras, Handlers handlers, Clock clock)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = nodes;
  m.node = node;
  m.cameras = std::move(cameras);
  m.handlers = std::move(handlers);
  m.clock = clock ? std::move(clock) : Clock(DefaultNow);
  try {
    m.dealer.set(zmq::sockopt::routing_id, node.name);
    m.dealer.set(zmq::sockopt::linger, 0);
    m.dealer.set(zmq::sockopt::immediate, 1);  // queue nothing for a fusion node not there
    m.dealer.set(zmq::sockopt::sndhwm, 1000);
    m.dealer.set(zmq::sockopt::reconnect_ivl, 100);
    m.dealer.set(zmq::sockopt::maxmsgsize, kMaxMessageBytes);
    if (!nodes.curve_public_key.empty()) {
      const CurveKeyPair mine = GenerateCurveKeyPair();
      m.dealer.set(zmq::sockopt::curve_serverkey, nodes.curve_public_key);
      m.dealer.set(zmq::sockopt::curve_publickey, mine.public_key);
      m.dealer.set(zmq::sockopt::curve_secretkey, mine.secret_key);
    } else if (!IsLocalEndpoint(nodes.endpoint)) {
      throw std::runtime_error("not a loopback address: the node link needs CURVE keys");
    }
    m.dealer.connect(nodes.endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(
        fmt::format("nodes.fusion.endpoint '{}': {}", nodes.endpoint, e.what()));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(
        fmt::format("nodes.fusion.endpoint '{}': {}", nodes.endpoint, e.what()));
  }
  m.thread = std::thread([&m] { m.Loop(); });
  m.worker = std::thread([&m] { m.Work(); });
}

CaptureLink::~CaptureLink() { Stop(); }

void CaptureLink::Stop() {
  {
    std::lock_guard<std::mutex> lock(impl_->jobs_mutex);
    impl_->stopping = true;
  }
  impl_->wake.Signal();
  impl_->jobs_ready.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
  if (impl_->worker.joinable()) impl_->worker.join();
}

void CaptureLink::SendFrame(int camera, const FrameMetadata& meta, const ViewDetections* detections,
                            int detection_age, int width, int height, std::int64_t session_frame) {
  Impl& m = *impl_;
  {
    // Not (yet, or no longer) accepted: the fusion node would drop it.
    std::lock_guard<std::mutex> lock(m.mutex);
    if (!m.accepted) return;
  }
  pb::NodeMessage msg = Envelope(m.node.name);
  pb::ViewFrame* f = msg.mutable_view_frame();
  f->set_camera(m.cameras.at(camera));
  f->set_frame_id(meta.frame_id);
  f->set_device_timestamp_ns(meta.device_timestamp_ns);
  f->set_host_timestamp_ns(meta.host_timestamp_ns);
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    f->set_clock_offset_ns(m.clock_offset.offset_ns());
    f->set_clock_synchronised(m.clock_offset.valid());
  }
  f->set_status(ToProto(meta.status));
  f->set_width(width);
  f->set_height(height);
  f->set_session_frame(session_frame);
  if (detections) {
    f->set_detected(true);
    f->set_detection_age(detection_age);
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      if (!(detections->confidence[k] > 0)) continue;
      pb::Joint2D* j = f->add_detections();
      j->set_joint(k);
      j->set_u(detections->uv[k].x());
      j->set_v(detections->uv[k].y());
      j->set_confidence(std::min(1.0, detections->confidence[k]));
    }
  }
  m.Queue(msg);
}

void CaptureLink::SendSegment(std::uint64_t request_id, int camera, std::int64_t frame_id,
                              const ViewSegment& s) {
  Impl& m = *impl_;
  pb::NodeMessage msg = Envelope(m.node.name);
  pb::ViewSegment* v = msg.mutable_view_segment();
  v->set_request(request_id);
  v->set_camera(m.cameras.at(camera));
  v->set_frame_id(frame_id);
  v->set_has_image(s.has_image);
  if (s.has_image) {
    v->set_labels_width(s.labels.cols);
    v->set_labels_height(s.labels.rows);
    v->set_roi_x(s.roi.x);
    v->set_roi_y(s.roi.y);
    v->set_roi_width(s.roi.width);
    v->set_roi_height(s.roi.height);
    const std::vector<unsigned char> png = EncodeRoiLabels(s.labels, s.roi);
    v->set_labels_png(png.data(), png.size());
    for (double a : s.quality.area) v->add_area(a);
    for (double a : s.quality.area_change) v->add_area_change(a);
    v->set_prior_iou(s.quality.prior_iou);
    v->set_energy_per_pixel(s.quality.energy_per_pixel);
    v->set_open_pixels(s.open_pixels);
    v->set_free_pixels(s.free_pixels);
    v->set_segmentation_ms(s.ms);
  }
  m.Queue(msg);
}

void CaptureLink::SetReady() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->ready = true;
  }
  impl_->SendHello();
}

void CaptureLink::SetReplayFinished() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->replay_finished = true;
  }
  impl_->SendHello();  // at once, not at the next second
}

bool CaptureLink::accepted() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->accepted;
}
std::optional<TimestampNs> CaptureLink::replay_epoch_ns() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->accepted || impl_->replay_epoch_ns == 0 || !impl_->clock_offset.valid())
    return std::nullopt;
  return impl_->replay_epoch_ns - impl_->clock_offset.offset_ns();
}

std::string CaptureLink::refused() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->refused;
}
TimestampNs CaptureLink::clock_offset_ns() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->clock_offset.offset_ns();
}
bool CaptureLink::clock_synchronised() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->clock_offset.valid();
}
std::int64_t CaptureLink::bytes_sent() const { return impl_->bytes_sent.load(); }

void CaptureLink::HandleMessage(const void* data, size_t size) {
  zmq::message_t body(data, size);
  try {
    impl_->Handle(body);
  } catch (const std::exception& e) {
    Log()->error("capture node '{}': a message from the fusion node failed: {}", impl_->node.name,
                 e.what());
  }
}

}  // namespace stagecap
