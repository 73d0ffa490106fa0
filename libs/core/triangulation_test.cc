#include "core/triangulation.h"

#include <random>

#include <catch2/catch.hpp>

#include "core/camera_ring.h"
#include "core/random.h"

namespace stagecap {
namespace {

TEST_CASE("DLT triangulation recovers points from distorted pixels") {
  CameraRingOptions o;
  o.distortion = {-0.2, 0.05, 0.001, 0.0, 0.0};
  const auto cams = MakeCameraRing(o);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p = o.look_at_world + DrawVector<3>(u, rng);
    std::vector<PointObservation> obs;
    for (const Camera& c : cams) obs.push_back({&c, *c.Project(p), 1.0});
    const auto x = TriangulateDlt(obs);
    REQUIRE(x.has_value());
    CHECK((*x - p).norm() < 1e-8);
    // Two views suffice; weight 0 removes a view.
    obs[1].weight = obs[2].weight = 0;
    REQUIRE(TriangulateDlt(obs).has_value());
    CHECK((*TriangulateDlt(obs) - p).norm() < 1e-8);
    obs[3].weight = 0;
    CHECK_FALSE(TriangulateDlt(obs).has_value());
  }
}

TEST_CASE("DLT triangulation with noise stays close") {
  const auto cams = MakeCameraRing(CameraRingOptions{});
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0, 1.0);  // 1 px
  const Eigen::Vector3d p(0.1, -0.2, 1.3);
  std::vector<PointObservation> obs;
  for (const Camera& c : cams) {
    obs.push_back({&c, *c.Project(p) + DrawVector<2>(noise, rng), 1.0});
  }
  const auto x = TriangulateDlt(obs);
  REQUIRE(x.has_value());
  CHECK((*x - p).norm() < 0.02);  // ~1 px at 3.5 m with f=554 px is ~6 mm
}

}  // namespace
}  // namespace stagecap
