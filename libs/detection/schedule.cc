#include "detection/schedule.h"

#include <algorithm>
#include <cmath>

#include "core/options.h"

namespace stagecap {

bool DetectionScheduleOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(frame_budget_ms, 0.0);
  STAGECAP_CHECK_OPTION_GE(max_stride, 1);
  STAGECAP_CHECK_OPTION_GT(smoothing, 0.0);
  STAGECAP_CHECK_OPTION_LE(smoothing, 1.0);
  return true;
}

DetectionSchedule::DetectionSchedule(const DetectionScheduleOptions& options) : options_(options) {
  ThrowIfInvalid(options_, "DetectionScheduleOptions");
}

bool DetectionSchedule::ShouldRun(std::int64_t frame) const {
  return last_run_ < 0 || frame - last_run_ >= stride_;
}

void DetectionSchedule::Report(std::int64_t frame, double ms) {
  mean_ms_ = last_run_ < 0 ? ms : (1 - options_.smoothing) * mean_ms_ + options_.smoothing * ms;
  last_run_ = frame;
  const double k = std::ceil(mean_ms_ / options_.frame_budget_ms - 1e-9);
  stride_ = std::clamp(static_cast<int>(k), 1, options_.max_stride);
}

}  // namespace stagecap
