#include "io/pose_motion.h"

#include <cmath>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

// A wrist moving along a smooth, non-periodic curve; `delay` frames late.
std::vector<PoseFrame> Wrist(int frames, double delay) {
  std::vector<PoseFrame> v;
  for (int f = 0; f < frames; ++f) {
    const double t = (f - delay) / 30.0;
    PoseFrame p;
    p.frame = f;
    p.joints["l_wrist"] = {0.4 * std::sin(2.1 * t) + 0.1 * std::sin(7.3 * t),
                           0.3 * std::cos(1.3 * t), 1.2 + 0.2 * std::sin(4.7 * t)};
    v.push_back(p);
  }
  return v;
}

TEST_CASE("mean acceleration: 2a per frame^2 for p = a f^2, gaps are not bridged") {
  std::vector<PoseFrame> v;
  for (int f = 0; f < 20; ++f) {
    if (f == 10) continue;  // a missing frame: frames 9 and 11 have no centre
    PoseFrame p;
    p.frame = f;
    p.joints["neck"] = Eigen::Vector3d(0.001 * f * f, 0, 1.5);
    v.push_back(p);
  }
  CHECK(*MeanAccelerationMm(v, "neck") == Approx(2.0));
  CHECK_FALSE(MeanAccelerationMm(v, "head"));
  v[9].joints["neck"].x() += 0.01;  // moves frame 8's acceleration only (9 has no frame 10)
  CHECK(*MeanAccelerationMm(v, "neck") == Approx(2.0 + 10.0 / 15));
}

TEST_CASE("lag: whole and fractional delays are recovered, early is negative") {
  const auto ref = Wrist(200, 0);
  CHECK(*LagFrames(ref, ref, "l_wrist") == Approx(0).margin(1e-9));
  CHECK(*LagFrames(Wrist(200, 3), ref, "l_wrist") == Approx(3).margin(0.05));
  CHECK(*LagFrames(Wrist(200, 0.5), ref, "l_wrist") == Approx(0.5).margin(0.1));
  CHECK(*LagFrames(Wrist(200, -2), ref, "l_wrist") == Approx(-2).margin(0.05));
  CHECK_FALSE(LagFrames(Wrist(8, 0), ref, "l_wrist"));
  CHECK_FALSE(LagFrames(ref, ref, "r_wrist"));
}

}  // namespace
}  // namespace stagecap
