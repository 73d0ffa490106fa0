#pragma once
// Random vectors drawn in a fixed order.
//
// `Eigen::Vector3d(d(rng), d(rng), d(rng))` leaves the order of the draws to
// the compiler (GCC draws the last coordinate first, Clang the first), so the
// same seed gave different points, rooms and board poses per compiler.
// DrawVector makes one draw a statement, last coordinate first: GCC's order,
// the one the simulator's sessions and the accuracy tables were made with.

#include <Eigen/Core>

namespace stagecap {

// N draws of dist (any <random> distribution over double) from rng.
template <int N, typename Dist, typename Rng>
Eigen::Matrix<double, N, 1> DrawVector(Dist& dist, Rng& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = N - 1; i >= 0; --i) v(i) = dist(rng);
  return v;
}

}  // namespace stagecap
