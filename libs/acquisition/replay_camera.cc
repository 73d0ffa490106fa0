#include "acquisition/replay_camera.h"

#include <chrono>

#include <fmt/format.h>

#include "core/logging.h"
#include "core/options.h"
#include "io/session.h"

namespace stagecap {

bool ReplayOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(speed, 0.0);
  STAGECAP_CHECK_OPTION_GT(preload_max_mb, 0.0);
  return true;
}

ReplayCamera::ReplayCamera(std::string name, std::filesystem::path session_dir,
                           std::string session_camera, ReplayOptions options)
    : CameraDevice(std::move(name)),
      session_dir_(std::move(session_dir)),
      session_camera_(std::move(session_camera)),
      options_(options) {
  if (session_camera_.empty()) session_camera_ = this->name();
  ThrowIfInvalid(options_, "ReplayOptions");
}

ReplayCamera::~ReplayCamera() {
  try {
    Close();
  } catch (const std::exception& e) {
    GetLogger("acquisition")->warn("{}", e.what());
  }
}

void ReplayCamera::DoOpen() {
  try {
    reader_ = std::make_unique<SessionReader>(session_dir_);
  } catch (const std::exception& e) {
    Fail(fmt::format("cannot open session: {}", e.what()));
  }
  index_ = -1;
  std::vector<std::string> names;
  for (int c = 0; c < static_cast<int>(reader_->cameras().size()); ++c) {
    names.push_back(reader_->cameras()[c].name);
    if (reader_->cameras()[c].name == session_camera_) index_ = c;
  }
  if (index_ < 0) {
    reader_.reset();
    Fail(fmt::format("session {} has no camera '{}' (it has: {})", session_dir_.string(),
                     session_camera_, fmt::join(names, ", ")));
  }
  if (reader_->num_frames() == 0) {
    reader_.reset();
    Fail(fmt::format("session {} has no frames", session_dir_.string()));
  }
  preloaded_.clear();
  if (options_.preload) {
    const Camera& cam = reader_->cameras()[index_];
    const double mb = 3.0 * cam.width * cam.height * reader_->num_frames() / (1024.0 * 1024.0);
    if (mb > options_.preload_max_mb) {
      reader_.reset();
      Fail(fmt::format("preloading camera '{}' of {} needs {:.0f} MB, above preload_max_mb {:.0f}",
                       session_camera_, session_dir_.string(), mb, options_.preload_max_mb));
    }
    const auto& index = reader_->index(index_);
    preloaded_.resize(reader_->num_frames());
    for (std::int64_t k = 0; k < reader_->num_frames(); ++k) {
      if (index[k].status == FrameStatus::kMissing) continue;
      try {
        preloaded_[k] = reader_->ReadFrame(index_, k).clone();
      } catch (const std::exception& e) {
        reader_.reset();
        preloaded_.clear();
        Fail(fmt::format("preloading frame {} of camera '{}': {}", k, session_camera_, e.what()));
      }
    }
  }
  info_.backend = "replay";
  info_.id = session_camera_;
  info_.serial = session_dir_.string();
  info_.model = "session " + reader_->info().name;
  info_.protocol = "replay";
}

void ReplayCamera::DoConfigure(const StreamConfig& config) {
  const Camera& cam = reader_->cameras()[index_];
  if (config.width != cam.width || config.height != cam.height || config.offset_x != 0 ||
      config.offset_y != 0)
    Fail(fmt::format("size {}x{}+{}+{} not available: the session records {}x{}", config.width,
                     config.height, config.offset_x, config.offset_y, cam.width, cam.height));
  if (config.trigger != TriggerMode::kFreeRun) Fail("replay cameras are free-running only");
}

void ReplayCamera::DoSetControls(const CameraControls& controls) {
  if (controls.exposure_us || controls.gain_db) Fail("exposure and gain are fixed in a recording");
}

void ReplayCamera::DoStart() {
  stop_ = false;
  finished_ = false;
  if (options_.gate) ++options_.gate->started;
  thread_ = std::thread([this] { Run(); });
}

void ReplayCamera::Run() {
  const auto& index = reader_->index(index_);
  const std::int64_t n = reader_->num_frames();
  const TimestampNs t0 = index[0].timestamp_ns;
  const TimestampNs period_ns = static_cast<TimestampNs>(1e9 / reader_->info().fps);
  const TimestampNs duration_ns = index[n - 1].timestamp_ns - t0 + period_ns;
  if (options_.gate) {
    const TimestampNs give_up = MonotonicNowNs() + SecondsToNs(options_.gate->timeout_s);
    while (!stop_.load() && options_.gate->started.load() < options_.gate->expected &&
           MonotonicNowNs() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  TimestampNs start_ns = MonotonicNowNs();
  if (options_.epoch) {
    TimestampNs expected = 0;
    const TimestampNs mine = start_ns + SecondsToNs(options_.epoch_delay_s);
    start_ns = options_.epoch->compare_exchange_strong(expected, mine) ? mine : expected;
  }
  for (std::int64_t loop = 0; !stop_.load(); ++loop) {
    for (std::int64_t k = 0; k < n && !stop_.load(); ++k) {
      const FrameIndexEntry& e = index[k];
      const TimestampNs recorded_ns = e.timestamp_ns - t0 + loop * duration_ns;
      if (options_.pacing == ReplayPacing::kRecorded) {
        TimestampNs due =
            start_ns + static_cast<TimestampNs>(static_cast<double>(recorded_ns) / options_.speed);
        while (!stop_.load()) {
          if (options_.epoch && options_.epoch->load() != start_ns) {
            // The epoch was moved (a capture node told the fusion node's).
            start_ns = options_.epoch->load();
            due = start_ns +
                  static_cast<TimestampNs>(static_cast<double>(recorded_ns) / options_.speed);
          }
          const TimestampNs wait = due - MonotonicNowNs();
          if (wait <= 0) break;
          std::this_thread::sleep_for(
              std::chrono::nanoseconds(std::min<TimestampNs>(wait, 20'000'000)));
        }
        if (options_.skip_late && MonotonicNowNs() - due > 2 * period_ns) continue;
      }
      if (stop_.load()) break;
      if (e.status == FrameStatus::kMissing) continue;
      FramePtr frame;
      if (options_.pacing == ReplayPacing::kConsumer) {
        while (!stop_.load() && !(frame = pool().Acquire(50'000'000))) {
        }
        if (!frame) break;
      } else {
        frame = pool().TryAcquire();
        if (!frame) {
          CountDrop();
          continue;
        }
      }
      cv::Mat image;
      if (options_.preload) {
        image = preloaded_[k];
      } else {
        try {
          image = reader_->ReadFrame(index_, k);
        } catch (const std::exception& ex) {
          ReportLoss(ex.what());
          return;
        }
      }
      image.copyTo(frame->image);  // decode target is the reader's; one copy into the pool
      frame->meta.frame_id = k + loop * n;
      frame->meta.device_timestamp_ns = e.timestamp_ns + loop * duration_ns + kNsPerSecond;
      frame->meta.host_timestamp_ns = MonotonicNowNs();
      frame->meta.status =
          e.status == FrameStatus::kOk ? CaptureStatus::kOk : CaptureStatus::kIncomplete;
      Deliver(std::move(frame));
    }
    if (!options_.loop) break;
  }
  finished_ = true;
}

void ReplayCamera::DoStop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ReplayCamera::DoClose() {
  reader_.reset();
  preloaded_.clear();
}

}  // namespace stagecap
