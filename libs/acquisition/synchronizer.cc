#include "acquisition/synchronizer.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "core/check.h"
#include "core/logging.h"
#include "core/options.h"

namespace stagecap {

const char* SyncPolicyName(SyncPolicy p) {
  return p == SyncPolicy::kTimestamp ? "timestamp" : "frame_id";
}

std::optional<SyncPolicy> ParseSyncPolicy(const std::string& name) {
  if (name == "timestamp") return SyncPolicy::kTimestamp;
  if (name == "frame_id") return SyncPolicy::kFrameId;
  return std::nullopt;
}

const char* ViewStatusName(ViewStatus s) {
  switch (s) {
    case ViewStatus::kPresent:
      return "present";
    case ViewStatus::kMissing:
      return "missing";
    case ViewStatus::kLost:
      return "lost";
  }
  return "?";
}

bool SynchronizerOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(fps, 0.0);
  STAGECAP_CHECK_OPTION_GT(tolerance_periods, 0.0);
  STAGECAP_CHECK_OPTION_LE(tolerance_periods, 1.0);
  STAGECAP_CHECK_OPTION_GT(deadline_periods, 0.0);
  STAGECAP_CHECK_OPTION_GE(max_pending, 1);
  STAGECAP_CHECK_OPTION_GE(queue_capacity, 1);
  STAGECAP_CHECK_OPTION_GE(offset_window, 1);
  return true;
}

int SyncedFrameset::num_present() const {
  int n = 0;
  for (const auto& v : views) n += v != nullptr;
  return n;
}

Synchronizer::Synchronizer(int num_cameras, const SynchronizerOptions& options, Clock clock)
    : num_cameras_(num_cameras),
      options_((ThrowIfInvalid(options, "SynchronizerOptions"), options)),
      clock_(clock ? std::move(clock) : Clock(MonotonicNowNs)),
      real_clock_(!clock),
      period_ns_(options.period_ns()),
      deadline_ns_(static_cast<TimestampNs>(options.deadline_periods * 1e9 / options.fps)),
      cameras_(num_cameras) {
  STAGECAP_CHECK(num_cameras >= 1);
}

void Synchronizer::ResetCameraLocked(CameraState& cam) {
  cam.window.clear();
  cam.samples = 0;
  cam.anchored = false;
  cam.id_wraps = 0;
  cam.has_phase = false;
  cam.has_last = false;
  cam.drift_ppm = 0;
}

TimestampNs Synchronizer::CommonTimeLocked(CameraState& cam, const FrameMetadata& meta) {
  TimestampNs t = meta.host_timestamp_ns;
  if (meta.device_timestamp_ns != 0) {
    if (options_.estimate_clock_offsets) {
      const TimestampNs sample = meta.host_timestamp_ns - meta.device_timestamp_ns;
      // A jump of more than a second is a clock reset (reconnect): start over.
      if (!cam.window.empty() && std::llabs(sample - cam.window.front().second) > kNsPerSecond)
        ResetCameraLocked(cam);
      while (!cam.window.empty() && cam.window.back().second >= sample) cam.window.pop_back();
      cam.window.emplace_back(cam.samples, sample);
      while (cam.window.front().first <= cam.samples - options_.offset_window)
        cam.window.pop_front();
      if (cam.samples == 0) {
        cam.first_offset_ns = sample;
        cam.first_host_ns = meta.host_timestamp_ns;
      }
      ++cam.samples;
      cam.offset_ns = cam.window.front().second;
      const TimestampNs span = meta.host_timestamp_ns - cam.first_host_ns;
      if (span > kNsPerSecond)
        cam.drift_ppm = 1e6 * static_cast<double>(cam.offset_ns - cam.first_offset_ns) /
                        static_cast<double>(span);
      t = meta.device_timestamp_ns + cam.offset_ns;
    } else {
      t = meta.device_timestamp_ns;
    }
  }
  return t;
}

double Synchronizer::MeanPhaseLocked(int except) const {
  double sum = 0;
  int n = 0;
  for (int c = 0; c < num_cameras_; ++c)
    if (c != except && cameras_[c].active && cameras_[c].has_phase) sum += cameras_[c].phase, ++n;
  return n > 0 ? sum / n : 0.0;
}

std::int64_t Synchronizer::SlotLocked(int camera, TimestampNs t, const FrameMetadata& meta) {
  CameraState& cam = cameras_[camera];
  if (!has_epoch_) {
    has_epoch_ = true;
    epoch_ns_ = t;
  }
  const double x = static_cast<double>(t - epoch_ns_) / static_cast<double>(period_ns_);
  const double mean = MeanPhaseLocked(camera);
  std::int64_t slot = 0;
  if (!cam.has_phase) {
    slot = std::llround(x - mean);
    // A camera joining cannot add to framesets already given out.
    if (has_emitted_ && slot <= last_emitted_slot_) slot = last_emitted_slot_ + 1;
    cam.phase = x - static_cast<double>(slot);
    cam.has_phase = true;
    cam.join_slot = slot;
  } else {
    slot = std::llround(x - cam.phase);
    // The camera's next frame id, within 0.9 period of its next slot (a full
    // period would keep a drifting camera from slipping a slot when its phase
    // wraps, below):
    // that slot, whatever the rounding says. A frame whose timestamp came
    // late (cameras that stamp on a host thread, like Aravis's Fake ones,
    // when a busy CPU wakes that thread a half period late) would otherwise
    // take the next slot and leave its own frameset without this view.
    if (cam.has_last && meta.frame_id != 0 && meta.frame_id == cam.last_frame_id + 1 &&
        std::abs(x - cam.phase - static_cast<double>(cam.last_slot + 1)) < 0.9)
      slot = cam.last_slot + 1;
    const double residual = x - static_cast<double>(slot) - cam.phase;
    if (std::abs(residual) > options_.tolerance_periods) ++cam.off_grid;
    cam.phase += 0.1 * residual;
    // Stay within half a period of the others: a drifting camera slips a slot.
    if (cam.phase - mean > 0.5) cam.phase -= 1;
    if (cam.phase - mean < -0.5) cam.phase += 1;
  }
  if (options_.policy == SyncPolicy::kFrameId) {
    if (cam.anchored && meta.frame_id < cam.last_raw_id && cam.last_raw_id >= 65000 &&
        cam.last_raw_id <= 65535 && meta.frame_id < 1000)
      cam.id_wraps += 65535;  // GVSP 16-bit block id wrapped (0 is never used)
    cam.last_raw_id = meta.frame_id;
    const std::int64_t id = meta.frame_id + cam.id_wraps;
    if (!cam.anchored || id <= cam.last_id) {
      // Ids that went back (a restarted camera) start a numbering of their own.
      const bool restarted = cam.anchored;
      cam.anchored = true;
      cam.anchor_id = id;
      if (options_.shared_frame_ids && has_group_anchor_ && !restarted) {
        cam.anchor_slot = group_anchor_slot_ + (id - group_anchor_id_);
      } else {
        cam.anchor_slot = has_emitted_ ? std::max(slot, last_emitted_slot_ + 1) : slot;
        if (!has_group_anchor_) {
          has_group_anchor_ = true;
          group_anchor_id_ = id;
          group_anchor_slot_ = cam.anchor_slot;
        }
      }
      cam.join_slot = std::min(cam.join_slot, cam.anchor_slot);
    }
    cam.last_id = id;
    slot = cam.anchor_slot + (id - cam.anchor_id);
  }
  return slot;
}

void Synchronizer::Push(FramePtr frame) {
  STAGECAP_CHECK(frame != nullptr);
  const int c = frame->meta.camera;
  STAGECAP_CHECK_MSG(c >= 0 && c < num_cameras_, "camera index {}", c);
  const TimestampNs now = clock_();
  std::lock_guard lock(mutex_);
  CameraState& cam = cameras_[c];
  ++cam.frames_in;
  if (!cam.active) {
    // A camera that delivers is active (it starts streaming before its owner
    // can call SetCameraActive).
    cam.active = true;
    ResetCameraLocked(cam);
  }
  const TimestampNs t = CommonTimeLocked(cam, frame->meta);
  std::int64_t slot = SlotLocked(c, t, frame->meta);
  // Two frames of one camera in a slot (a camera running fast): the later one
  // takes the next slot.
  if (cam.has_last && slot <= cam.last_slot) slot = cam.last_slot + 1;
  if (cam.has_last) cam.skipped += slot - cam.last_slot - 1;
  cam.has_last = true;
  cam.last_slot = slot;
  cam.last_frame_id = frame->meta.frame_id;

  if (has_emitted_ && slot <= last_emitted_slot_) {
    ++cam.late;
    GetLogger("acquisition")
        ->debug("sync: late frame {} of camera {} dropped", frame->meta.frame_id, c);
    EmitReadyLocked(now, false);
    return;
  }
  const bool new_head = pending_.empty() || slot < pending_.front().slot;
  auto it = std::lower_bound(pending_.begin(), pending_.end(), slot,
                             [](const Pending& q, std::int64_t v) { return q.slot < v; });
  if (it == pending_.end() || it->slot != slot) {
    Pending p;
    p.slot = slot;
    p.ref_ns = t;
    p.deadline_host_ns = now + deadline_ns_;
    p.views.resize(num_cameras_);
    p.times.assign(num_cameras_, 0);
    it = pending_.insert(it, std::move(p));
  }
  it->views[c] = std::move(frame);
  it->times[c] = t;
  EmitReadyLocked(now, false);
  // A new oldest frameset brings its deadline: the waiting consumer re-arms.
  if (new_head) ready_.notify_one();
}

bool Synchronizer::HeadReadyLocked(TimestampNs now) const {
  const Pending& head = pending_.front();
  if (static_cast<int>(pending_.size()) > options_.max_pending) return true;
  if (now >= head.deadline_host_ns) return true;
  for (int c = 0; c < num_cameras_; ++c) {
    if (head.views[c] || !cameras_[c].active) continue;
    // Still possible unless the camera has moved past this frameset.
    if (!cameras_[c].has_last || cameras_[c].last_slot <= head.slot) return false;
  }
  return true;
}

void Synchronizer::EmitHeadLocked(TimestampNs now) {
  Pending head = std::move(pending_.front());
  pending_.pop_front();
  SyncedFrameset fs;
  fs.sequence = sequence_++;
  {
    // The frameset's time: the mean of its views' common times.
    double sum = 0;
    int n = 0;
    for (int c = 0; c < num_cameras_; ++c)
      if (head.views[c]) sum += static_cast<double>(head.times[c] - head.ref_ns), ++n;
    fs.timestamp_ns = head.ref_ns + static_cast<TimestampNs>(n > 0 ? sum / n : 0);
  }
  fs.views = std::move(head.views);
  fs.common_timestamp_ns = std::move(head.times);
  fs.status.resize(num_cameras_);
  for (int c = 0; c < num_cameras_; ++c) {
    const CameraState& cam = cameras_[c];
    const bool joined = cam.active && cam.has_last && head.slot >= cam.join_slot;
    fs.status[c] = fs.views[c] ? ViewStatus::kPresent
                   : joined    ? ViewStatus::kMissing
                               : ViewStatus::kLost;
  }
  fs.emitted_host_ns = now;
  has_emitted_ = true;
  last_emitted_slot_ = std::max(last_emitted_slot_, head.slot);
  ++stats_.emitted;
  if (fs.complete())
    ++stats_.complete;
  else
    ++stats_.incomplete;
  if (static_cast<int>(queue_.size()) >= options_.queue_capacity) {
    queue_.pop_front();
    ++stats_.dropped_overload;
  }
  queue_.push_back(std::move(fs));
  ready_.notify_one();
}

void Synchronizer::EmitReadyLocked(TimestampNs now, bool flush) {
  while (!pending_.empty() && (flush || HeadReadyLocked(now))) EmitHeadLocked(now);
}

void Synchronizer::SetCameraActive(int camera, bool active) {
  STAGECAP_CHECK(camera >= 0 && camera < num_cameras_);
  std::lock_guard lock(mutex_);
  CameraState& cam = cameras_[camera];
  if (cam.active == active) return;
  cam.active = active;
  if (active) ResetCameraLocked(cam);
  EmitReadyLocked(clock_(), false);
}

void Synchronizer::Poll() {
  std::lock_guard lock(mutex_);
  EmitReadyLocked(clock_(), false);
}

void Synchronizer::Flush() {
  std::lock_guard lock(mutex_);
  EmitReadyLocked(clock_(), true);
}

std::optional<SyncedFrameset> Synchronizer::Pop(TimestampNs timeout_ns) {
  const TimestampNs end = clock_() + timeout_ns;
  std::unique_lock lock(mutex_);
  for (;;) {
    EmitReadyLocked(clock_(), false);
    if (!queue_.empty()) {
      SyncedFrameset fs = std::move(queue_.front());
      queue_.pop_front();
      ++stats_.popped;
      return fs;
    }
    if (closed_) return std::nullopt;
    const TimestampNs now = clock_();
    if (now >= end) return std::nullopt;
    TimestampNs wake = end;
    if (!pending_.empty()) wake = std::min(wake, pending_.front().deadline_host_ns);
    // On the real clock, sleep until the next deadline; an injected clock
    // may jump, so it is polled in 1 ms steps.
    const TimestampNs wait_ns = real_clock_
                                    ? std::max<TimestampNs>(wake - now, 100'000)
                                    : std::clamp<TimestampNs>(wake - now, 100'000, 1'000'000);
    ready_.wait_for(lock, std::chrono::nanoseconds(wait_ns));
  }
}

void Synchronizer::Close() {
  std::lock_guard lock(mutex_);
  closed_ = true;
  ready_.notify_all();
}

SynchronizerStats Synchronizer::stats() const {
  std::lock_guard lock(mutex_);
  SynchronizerStats s = stats_;
  s.cameras.resize(num_cameras_);
  for (int c = 0; c < num_cameras_; ++c) {
    const CameraState& cam = cameras_[c];
    s.cameras[c].frames_in = cam.frames_in;
    s.cameras[c].late = cam.late;
    s.cameras[c].skipped = cam.skipped;
    s.cameras[c].off_grid = cam.off_grid;
    s.cameras[c].phase_periods = cam.phase;
    s.cameras[c].offset_ns = cam.offset_ns;
    s.cameras[c].drift_ppm = cam.drift_ppm;
    s.cameras[c].active = cam.active;
  }
  return s;
}

}  // namespace stagecap
