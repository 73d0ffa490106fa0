#include "detection/schedule.h"

#include <catch2/catch.hpp>

#include "core/options.h"

using namespace stagecap;

TEST_CASE("detection runs every frame within budget and every k-th frame when behind") {
  DetectionScheduleOptions o;
  o.frame_budget_ms = 33;
  o.smoothing = 1;  // follow the last measurement
  DetectionSchedule s(o);
  CHECK(s.Age(0) == -1);
  REQUIRE(s.ShouldRun(0));
  s.Report(0, 20);  // lite with ROI tracking: fits
  CHECK(s.stride() == 1);
  CHECK(s.ShouldRun(1));
  s.Report(1, 80);  // a person-detector frame on heavy: 3 frames' worth
  CHECK(s.stride() == 3);
  CHECK_FALSE(s.ShouldRun(2));
  CHECK_FALSE(s.ShouldRun(3));
  CHECK(s.ShouldRun(4));
  CHECK(s.Age(3) == 2);
  s.Report(4, 1000);  // stalled: capped
  CHECK(s.stride() == o.max_stride);
  s.Report(12, 10);  // recovered
  CHECK(s.stride() == 1);
}

TEST_CASE("the running mean smooths one slow frame") {
  DetectionScheduleOptions o;
  o.frame_budget_ms = 33;
  o.smoothing = 0.2;
  DetectionSchedule s(o);
  for (int f = 0; f < 10; ++f) s.Report(f, 25);
  s.Report(10, 60);  // one detector frame: mean 32, still every frame
  CHECK(s.mean_ms() == Approx(0.8 * 25 + 0.2 * 60));
  CHECK(s.stride() == 1);
  o.max_stride = 0;
  CHECK_THROWS_AS(DetectionSchedule(o), OptionsError);
}
