#include "tracking/pose_filter.h"

#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "core/yaml_map.h"

namespace stagecap {
namespace {

constexpr double kFps = 30;
constexpr TimestampNs kPeriodNs = 33'333'333;

// A slow motion of every DOF: sinusoids of 0.1-0.3 Hz, 0.15 rad about the
// middle of each DOF's range, the root walking along x at 0.3 m/s.
Eigen::VectorXd SmoothPose(const Skeleton& sk, double t_s) {
  Eigen::VectorXd q = sk.RestPose();
  for (int d = 0; d < sk.num_dofs(); ++d) {
    const Dof& dof = sk.dofs()[d];
    const double f_hz = 0.1 + 0.2 * ((d * 7) % 10) / 10.0;
    if (dof.type == DofType::kTx) {
      q(d) = 0.3 * t_s;
    } else if (dof.type != DofType::kRotation) {
      q(d) = dof.type == DofType::kTz ? 0.02 * std::sin(2 * M_PI * t_s) : 0;
    } else {
      const double lo = std::max(dof.min, -1.5), hi = std::min(dof.max, 1.5);
      q(d) = 0.5 * (lo + hi) + 0.15 * std::sin(2 * M_PI * f_hz * t_s + d);
    }
  }
  return q;
}

double MeanAbs(const Eigen::VectorXd& v) { return v.cwiseAbs().mean(); }

TEST_CASE("one euro filter: passes a constant, removes noise, lags less with beta") {
  OneEuroFilter f({1.0, 0.0, 1.0});
  const Eigen::VectorXd c = Eigen::Vector2d(0.3, -2.0);
  for (int i = 0; i < 5; ++i) CHECK((f.Filter(c, 1 / kFps) - c).norm() < 1e-12);

  // White noise (sigma 1) around 0: the output's spread drops by far.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  OneEuroFilter g({1.0, 0.0, 1.0});
  double sum_sq = 0;
  for (int i = 0; i < 3000; ++i) {
    const double y = g.Filter(Eigen::VectorXd::Constant(1, n(rng)), 1 / kFps)[0];
    if (i > 100) sum_sq += y * y;
  }
  const double sigma_out = std::sqrt(sum_sq / 2899);
  CHECK(sigma_out < 0.35);  // a first-order low-pass at 1 Hz and 30 Hz passes ~0.32 sigma

  // A ramp of 1 unit/s: the lag behind it is about 1 / (2 pi cutoff) s, and
  // shrinks when the cut-off rises with the speed.
  auto lag_s = [](const OneEuroOptions& o) {
    OneEuroFilter r(o);
    double y = 0;
    for (int i = 0; i <= 300; ++i) y = r.Filter(Eigen::VectorXd::Constant(1, i / kFps), 1 / kFps)[0];
    return 300 / kFps - y;  // units behind = seconds behind at 1 unit/s
  };
  const double slow = lag_s({1.0, 0.0, 1.0}), fast = lag_s({1.0, 4.0, 1.0});
  CHECK(slow == Approx(1 / (2 * M_PI)).margin(0.005));
  CHECK(fast < 0.45 * slow);

  // Reset: the next sample passes unchanged.
  g.Reset();
  CHECK(g.Filter(Eigen::VectorXd::Constant(1, 5.0), 1 / kFps)[0] == 5.0);
}

// Runs a sequence through the filter; result[i] is frame i's output.
std::vector<Eigen::VectorXd> FilterAll(PoseFilter& filter, const std::vector<Eigen::VectorXd>& in) {
  std::vector<Eigen::VectorXd> out;
  for (size_t i = 0; i < in.size(); ++i)
    if (auto o = filter.Push(in[i], static_cast<TimestampNs>(i) * kPeriodNs)) out.push_back(*o);
  if (auto o = filter.Flush()) out.push_back(*o);
  return out;
}

TEST_CASE("pose filter: noisy poses come out closer to the motion and smoother, limits kept") {
  const Skeleton& sk = Skeleton::Default();
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0, 1);
  const int frames = 300;
  std::vector<Eigen::VectorXd> truth, noisy;
  for (int i = 0; i < frames; ++i) {
    truth.push_back(SmoothPose(sk, i / kFps));
    Eigen::VectorXd q = truth.back();
    for (int d = 0; d < sk.num_dofs(); ++d)
      q(d) += sk.dofs()[d].type == DofType::kRotation ? 0.03 * n(rng) : 0.008 * n(rng);
    noisy.push_back(sk.ClampToLimits(q));
  }
  for (int lag : {0, 1}) {
    PoseFilterOptions o;
    o.lag_frames = lag;
    PoseFilter filter(sk, o);
    const std::vector<Eigen::VectorXd> out = FilterAll(filter, noisy);
    REQUIRE(out.size() == noisy.size());  // one output per input, in order
    double err_in = 0, err_out = 0, acc_in = 0, acc_out = 0;
    for (int i = 30; i < frames - 1; ++i) {
      CHECK((sk.ClampToLimits(out[i]) - out[i]).cwiseAbs().maxCoeff() == 0);
      err_in += MeanAbs(noisy[i] - truth[i]);
      err_out += MeanAbs(out[i] - truth[i]);
      acc_in += MeanAbs(noisy[i + 1] - 2 * noisy[i] + noisy[i - 1]);
      acc_out += MeanAbs(out[i + 1] - 2 * out[i] + out[i - 1]);
    }
    INFO("lag " << lag << ": err in " << err_in << " out " << err_out << ", acc in " << acc_in
                << " out " << acc_out);
    CHECK(err_out < (lag ? 0.6 : 0.8) * err_in);
    CHECK(acc_out < (lag ? 0.3 : 0.6) * acc_in);
  }
}

TEST_CASE("pose filter: no lag behind a constant velocity, lag 1 gives each pose with the next") {
  const Skeleton& sk = Skeleton::Default();
  const int d = sk.JointIndex("l_elbow") >= 0 ? sk.joint(sk.JointIndex("l_elbow")).dofs[0] : 0;
  std::vector<Eigen::VectorXd> ramp;
  for (int i = 0; i < 90; ++i) {
    Eigen::VectorXd q = sk.RestPose();
    q(d) = 0.2 + 0.5 * i / kFps;  // 0.5 rad/s: within the elbow's range for 4 s
    q(0) = 0.8 * i / kFps;        // root walking at 0.8 m/s
    ramp.push_back(q);
  }
  for (int lag : {0, 1}) {
    PoseFilterOptions o;
    o.lag_frames = lag;
    PoseFilter filter(sk, o);
    const auto out = FilterAll(filter, ramp);
    REQUIRE(out.size() == ramp.size());
    // A constant velocity is the filter's model: once it has converged the
    // output is the input (a One Euro filter lags 1 / (2 pi cutoff) behind).
    CHECK(std::abs(out[80](d) - ramp[80](d)) < 1e-3);
    CHECK(std::abs(out[80](0) - ramp[80](0)) < 1e-3);
  }
  PoseFilter lag1(sk);
  CHECK_FALSE(lag1.Push(ramp[0], 0));        // held back
  CHECK(lag1.Push(ramp[1], kPeriodNs));      // frame 0 comes out
  CHECK((*lag1.Flush() - ramp[1]).norm() < 0.05);  // frame 1, filtered
  CHECK_FALSE(lag1.Flush());
}

TEST_CASE("pose filter: restarts on a gap and on time going back, the first pose passes") {
  const Skeleton& sk = Skeleton::Default();
  PoseFilterOptions o;
  o.max_gap_s = 0.2;
  o.lag_frames = 0;
  PoseFilter filter(sk, o);
  const Eigen::VectorXd a = SmoothPose(sk, 0), b = SmoothPose(sk, 1.0);
  CHECK((*filter.Push(a, 0) - a).norm() < 1e-12);
  CHECK((*filter.Push(b, kPeriodNs) - b).norm() > 1e-3);  // pulled towards a
  CHECK((*filter.Push(a, kPeriodNs + SecondsToNs(0.3)) - a).norm() < 1e-12);  // gap > 0.2 s
  CHECK((*filter.Push(b, kPeriodNs) - b).norm() < 1e-12);                     // back in time
  // Lag 1: a restart gives out the pose held back, as it was filtered.
  PoseFilter held(sk);
  CHECK_FALSE(held.Push(a, 0));
  const auto out = held.Push(b, SecondsToNs(1.0));  // gap
  REQUIRE(out);
  CHECK((*out - a).norm() < 1e-12);
  CHECK((*held.Flush() - b).norm() < 1e-12);
}

TEST_CASE("pose filter groups: by joint name, other joints by their ancestors") {
  const Skeleton& sk = Skeleton::Default();
  auto g = [&](const char* name) { return RotationGroupOfJoint(sk, sk.JointIndex(name)); };
  CHECK(g("pelvis") == PoseFilterGroup::kTorso);
  CHECK(g("chest") == PoseFilterGroup::kTorso);
  CHECK(g("head") == PoseFilterGroup::kHead);
  CHECK(g("l_clavicle") == PoseFilterGroup::kArms);
  CHECK(g("r_elbow") == PoseFilterGroup::kArms);
  CHECK(g("l_wrist") == PoseFilterGroup::kHands);
  CHECK(g("r_knee") == PoseFilterGroup::kLegs);
  CHECK(g("l_toe_end") == PoseFilterGroup::kFeet);
  // A joint added under the wrist (e.g. a finger) filters like the hand.
  std::string yaml = sk.ToYaml();
  yaml += "  - name: l_finger\n    parent: l_wrist\n    offset: [-0.05, 0, 0]\n"
          "    dofs: [[rz, -90, 90]]\n";
  const Skeleton custom = Skeleton::FromYaml(yaml, "custom");
  CHECK(RotationGroupOfJoint(custom, custom.JointIndex("l_finger")) == PoseFilterGroup::kHands);
}

TEST_CASE("pose filter settings: YAML round trip, bad values name the key") {
  PoseFilterOptions o;
  o.group(PoseFilterGroup::kHands) = {25.0, 0.035};
  o.max_gap_s = 0.25;
  o.lag_frames = 0;
  YamlMap m = YamlMap::Parse(PoseFilterOptionsYaml(o), "round_trip.yaml");
  PoseFilterOptions back;
  ReadPoseFilterOptions(m, &back);
  m.Finish();
  CHECK(back.group(PoseFilterGroup::kHands).accel_sigma == 25.0);
  CHECK(back.group(PoseFilterGroup::kHands).measurement_sigma == 0.035);
  CHECK(back.group(PoseFilterGroup::kArms).accel_sigma == o.group(PoseFilterGroup::kArms).accel_sigma);
  CHECK(back.max_gap_s == 0.25);
  CHECK(back.lag_frames == 0);

  YamlMap bad = YamlMap::Parse("arms: {accel_sigma: 0}\n", "svc.yaml");
  PoseFilterOptions x;
  try {
    ReadPoseFilterOptions(bad, &x);
    FAIL("no error");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("svc.yaml") && Catch::Contains("arms") &&
                             Catch::Contains("accel_sigma"));
  }
  YamlMap typo = YamlMap::Parse("legs: {accel_sigmaa: 1}\n", "svc.yaml");
  CHECK_THROWS_WITH(ReadPoseFilterOptions(typo, &x), Catch::Contains("accel_sigmaa"));
  YamlMap lag = YamlMap::Parse("lag_frames: 2\n", "svc.yaml");
  CHECK_THROWS_WITH(ReadPoseFilterOptions(lag, &x), Catch::Contains("lag_frames"));
}

}  // namespace
}  // namespace stagecap
