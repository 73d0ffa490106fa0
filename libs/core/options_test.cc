#include "core/options.h"

#include <catch2/catch.hpp>

#include "core/logging.h"
#include "core/time.h"

namespace stagecap {
namespace {

struct ExampleOptions {
  int count = 3;
  double sigma_px = 1.5;
  bool Check() const {
    STAGECAP_CHECK_OPTION_GE(count, 1);
    STAGECAP_CHECK_OPTION_GT(sigma_px, 0.0);
    return true;
  }
};

TEST_CASE("Options::Check reports the failing option and its value") {
  ExampleOptions o;
  CHECK(o.Check());
  CHECK_NOTHROW(ThrowIfInvalid(o, "ExampleOptions"));
  o.sigma_px = -2;
  CHECK_FALSE(o.Check());
  CHECK_THROWS_AS(ThrowIfInvalid(o, "ExampleOptions"), OptionsError);
  CHECK_THROWS_WITH(ThrowIfInvalid(o, "ExampleOptions"), Catch::Contains("ExampleOptions") &&
                                                             Catch::Contains("sigma_px") &&
                                                             Catch::Contains("-2"));
}

TEST_CASE("log levels parse and loggers are shared per subsystem") {
  CHECK(ParseLogLevel("debug") == spdlog::level::debug);
  CHECK(ParseLogLevel("off") == spdlog::level::off);
  CHECK_THROWS_WITH(ParseLogLevel("loud"), Catch::Contains("loud"));
  CHECK(GetLogger("test_a") == GetLogger("test_a"));
  CHECK(GetLogger("test_a") != GetLogger("test_b"));
  SetLogLevel(spdlog::level::warn);
  CHECK(GetLogger("test_a")->level() == spdlog::level::warn);
  CHECK(GetLogger("test_new")->level() == spdlog::level::warn);
  SetLogLevel(spdlog::level::info);
}

TEST_CASE("timestamps are integer nanoseconds without drift") {
  CHECK(FrameTimestampNs(0, 30) == 0);
  CHECK(FrameTimestampNs(1, 30) == 33333333);
  CHECK(FrameTimestampNs(30, 30) == kNsPerSecond);
  CHECK(FrameTimestampNs(3 * 3600 * 30, 30) == 3LL * 3600 * kNsPerSecond);  // 3 h, exact
  CHECK(FrameTimestampNs(12, 30) == 400000000);
  CHECK(SecondsToNs(1.5) == 1500000000);
  CHECK(NsToSeconds(250000000) == 0.25);
  const TimestampNs a = MonotonicNowNs();
  CHECK(MonotonicNowNs() >= a);
}

}  // namespace
}  // namespace stagecap
