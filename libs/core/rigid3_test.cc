#include "core/rigid3.h"
#include "core/random.h"

#include <random>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

TEST_CASE("Rigid3d composes, inverts and converts Rodrigues vectors") {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d r = 1.8 * DrawVector<3>(u, rng);
    const Eigen::Vector3d t = DrawVector<3>(u, rng);
    const Rigid3d a_from_b = Rigid3d::FromRodrigues(r, t);
    CHECK((a_from_b.RotationRodrigues() - r).norm() < 1e-12);
    const Eigen::Vector3d p = DrawVector<3>(u, rng);
    CHECK((a_from_b.Inverse() * (a_from_b * p) - p).norm() < 1e-12);
    const Rigid3d b_from_c = Rigid3d::FromRodrigues(-0.5 * t, r);
    CHECK(((a_from_b * b_from_c) * p - a_from_b * (b_from_c * p)).norm() < 1e-12);
    CHECK((a_from_b.ToMatrix() * p.homogeneous() - a_from_b * p).norm() < 1e-12);
  }
  CHECK(RotationFromRodrigues(Eigen::Vector3d::Zero()) == Eigen::Matrix3d::Identity());
  // Rotation by pi keeps its angle at pi (not 2 pi - pi about the flipped axis).
  const Rigid3d half_turn = Rigid3d::FromRodrigues({0, 0, M_PI}, Eigen::Vector3d::Zero());
  CHECK(half_turn.RotationRodrigues().norm() == Approx(M_PI));
  // A quarter turn about z maps x to y.
  const Rigid3d quarter = Rigid3d::FromRodrigues({0, 0, M_PI / 2}, Eigen::Vector3d::Zero());
  CHECK((quarter * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm() < 1e-15);
}

}  // namespace
}  // namespace stagecap
