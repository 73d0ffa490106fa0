#include "core/camera_self_check.h"

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

TEST_CASE("camera self-check passes on the default ring") {
  CameraSelfCheckOptions o;
  o.num_points = 300;
  const CameraSelfCheckReport r = RunCameraSelfCheck(o);
  REQUIRE(r.cameras.size() == 4);
  CHECK(r.passed);
  CHECK(r.toml_round_trip_ok);
  CHECK(r.max_triangulation_error_m < 1e-7);
  for (const auto& c : r.cameras) {
    CHECK(c.visible_fraction > 0.9);
    CHECK(c.max_ray_error_m < 1e-9);
  }
}

TEST_CASE("camera self-check fails when cameras look away from the volume") {
  CameraSelfCheckOptions o;
  o.num_points = 100;
  o.ring.look_at_world = {0, 0, 1.0};
  o.volume_half_extent_m = 0.5;
  o.ring.horizontal_fov_deg = 2.0;  // a telephoto that sees almost none of the volume
  const CameraSelfCheckReport r = RunCameraSelfCheck(o);
  CHECK_FALSE(r.passed);
}

}  // namespace
}  // namespace stagecap
