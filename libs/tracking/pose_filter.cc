#include "tracking/pose_filter.h"

#include <cmath>
#include <map>

#include <Eigen/LU>

#include <fmt/format.h>

#include "core/check.h"
#include "core/options.h"
#include "core/yaml_map.h"

namespace stagecap {

bool OneEuroOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(min_cutoff_hz, 0.0);
  STAGECAP_CHECK_OPTION_GE(beta, 0.0);
  STAGECAP_CHECK_OPTION_GT(derivative_cutoff_hz, 0.0);
  return true;
}

OneEuroFilter::OneEuroFilter(const OneEuroOptions& options) : options_(options) {
  ThrowIfInvalid(options_, "OneEuroOptions");
}

Eigen::VectorXd OneEuroFilter::Filter(const Eigen::VectorXd& x, double dt_s) {
  // Smoothing factor of a first-order low-pass with this cut-off at this rate.
  auto alpha = [dt_s](double cutoff_hz) {
    const double tau = 1.0 / (2 * M_PI * cutoff_hz);
    return 1.0 / (1.0 + tau / dt_s);
  };
  if (!initialised_ || dt_s <= 0) {
    initialised_ = true;
    x_ = x;
    dx_ = Eigen::VectorXd::Zero(x.size());
    return x_;
  }
  STAGECAP_CHECK(x.size() == x_.size());
  const double ad = alpha(options_.derivative_cutoff_hz);
  dx_ = ad * (x - x_) / dt_s + (1 - ad) * dx_;
  const double a = alpha(options_.min_cutoff_hz + options_.beta * dx_.norm());
  x_ = a * x + (1 - a) * x_;
  return x_;
}

const char* PoseFilterGroupName(PoseFilterGroup g) {
  switch (g) {
    case PoseFilterGroup::kRootPosition: return "root_position";
    case PoseFilterGroup::kTorso: return "torso";
    case PoseFilterGroup::kHead: return "head";
    case PoseFilterGroup::kArms: return "arms";
    case PoseFilterGroup::kHands: return "hands";
    case PoseFilterGroup::kLegs: return "legs";
    case PoseFilterGroup::kFeet: return "feet";
  }
  return "?";
}

PoseFilterGroup RotationGroupOfJoint(const Skeleton& skeleton, int joint) {
  static const std::map<std::string, PoseFilterGroup> kByName = {
      {"pelvis", PoseFilterGroup::kTorso},    {"spine", PoseFilterGroup::kTorso},
      {"chest", PoseFilterGroup::kTorso},     {"neck", PoseFilterGroup::kHead},
      {"head", PoseFilterGroup::kHead},       {"clavicle", PoseFilterGroup::kArms},
      {"shoulder", PoseFilterGroup::kArms},   {"elbow", PoseFilterGroup::kArms},
      {"wrist", PoseFilterGroup::kHands},     {"hand", PoseFilterGroup::kHands},
      {"hip", PoseFilterGroup::kLegs},        {"knee", PoseFilterGroup::kLegs},
      {"ankle", PoseFilterGroup::kFeet},      {"toe", PoseFilterGroup::kFeet}};
  for (int j = joint; j >= 0; j = skeleton.joint(j).parent) {
    std::string name = skeleton.joint(j).name;
    if (name.rfind("l_", 0) == 0 || name.rfind("r_", 0) == 0) name = name.substr(2);
    const auto it = kByName.find(name);
    if (it != kByName.end()) return it->second;
  }
  return PoseFilterGroup::kTorso;
}

bool KalmanGroupOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(accel_sigma, 0.0);
  STAGECAP_CHECK_OPTION_GT(measurement_sigma, 0.0);
  return true;
}

std::array<KalmanGroupOptions, kNumPoseFilterGroups> PoseFilterOptions::DefaultGroups() {
  std::array<KalmanGroupOptions, kNumPoseFilterGroups> g;
  g.fill({10.0, 0.02});  // rad/s^2, rad
  g[static_cast<int>(PoseFilterGroup::kRootPosition)] = {4.0, 0.006};  // m/s^2, m
  return g;
}

bool PoseFilterOptions::Check() const {
  for (const KalmanGroupOptions& g : groups)
    if (!g.Check()) return false;
  STAGECAP_CHECK_OPTION_GE(lag_frames, 0);
  STAGECAP_CHECK_OPTION_LE(lag_frames, 1);
  STAGECAP_CHECK_OPTION_GT(max_gap_s, 0.0);
  return true;
}

void ReadPoseFilterOptions(YamlMap& map, PoseFilterOptions* options) {
  options->max_gap_s = map.Get("max_gap_s", options->max_gap_s);
  options->lag_frames = map.Get("lag_frames", options->lag_frames);
  for (int g = 0; g < kNumPoseFilterGroups; ++g) {
    const char* name = PoseFilterGroupName(static_cast<PoseFilterGroup>(g));
    if (!map.Has(name)) {
      map.Get<bool>(name, false);  // a null entry is allowed and means "defaults"
      continue;
    }
    YamlMap m = map.Map(name);
    KalmanGroupOptions& o = options->groups[g];
    o.accel_sigma = m.Get("accel_sigma", o.accel_sigma);
    o.measurement_sigma = m.Get("measurement_sigma", o.measurement_sigma);
    m.Finish();
    if (!o.Check())
      throw ConfigError(fmt::format("{}: {}: invalid filter settings ({})", map.source(),
                                    map.path().empty() ? name : map.path() + "." + name,
                                    internal::LastOptionFailure()));
  }
  if (!(options->max_gap_s > 0))
    throw ConfigError(fmt::format("{}: {}: max_gap_s must be > 0", map.source(), map.path()));
  if (options->lag_frames < 0 || options->lag_frames > 1)
    throw ConfigError(fmt::format("{}: {}: lag_frames must be 0 or 1, got {}", map.source(),
                                  map.path(), options->lag_frames));
}

std::string PoseFilterOptionsYaml(const PoseFilterOptions& options) {
  std::string out =
      fmt::format("lag_frames: {}\nmax_gap_s: {}\n", options.lag_frames, options.max_gap_s);
  for (int g = 0; g < kNumPoseFilterGroups; ++g) {
    const KalmanGroupOptions& o = options.groups[g];
    out += fmt::format("{}: {{accel_sigma: {}, measurement_sigma: {}}}\n",
                       PoseFilterGroupName(static_cast<PoseFilterGroup>(g)), o.accel_sigma,
                       o.measurement_sigma);
  }
  return out;
}

PoseFilter::PoseFilter(const Skeleton& skeleton, const PoseFilterOptions& options)
    : skeleton_(skeleton), options_(options) {
  ThrowIfInvalid(options_, "PoseFilterOptions");
  dof_noise_.resize(skeleton_.num_dofs());
  for (int d = 0; d < skeleton_.num_dofs(); ++d) {
    const Dof& dof = skeleton_.dofs()[d];
    dof_noise_[d] = options_.group(dof.type == DofType::kRotation
                                       ? RotationGroupOfJoint(skeleton_, dof.joint)
                                       : PoseFilterGroup::kRootPosition);
  }
}

std::optional<Eigen::VectorXd> PoseFilter::Flush() {
  std::optional<Eigen::VectorXd> out;
  if (pending_) {
    out = Eigen::VectorXd(skeleton_.num_dofs());
    for (int d = 0; d < skeleton_.num_dofs(); ++d) (*out)[d] = now_[d].x[0];
    out = skeleton_.ClampToLimits(*out);
  }
  pending_ = false;
  have_prev_ = false;
  last_ns_.reset();
  return out;
}

std::optional<Eigen::VectorXd> PoseFilter::Push(const Eigen::VectorXd& dofs,
                                                TimestampNs timestamp_ns) {
  STAGECAP_CHECK(dofs.size() == skeleton_.num_dofs());
  const int n = skeleton_.num_dofs();
  std::optional<Eigen::VectorXd> restarted;
  double dt_s = last_ns_ ? NsToSeconds(timestamp_ns - *last_ns_) : 0.0;
  if (last_ns_ && (dt_s <= 0 || dt_s > options_.max_gap_s)) {
    restarted = Flush();
    dt_s = 0;
  }
  if (!last_ns_) {
    now_.assign(n, {});
    for (int d = 0; d < n; ++d) {
      const KalmanGroupOptions& k = dof_noise_[d];
      const double v0 = 0.5 * k.accel_sigma;  // velocity std at the start, units/s
      now_[d].x = {dofs[d], 0.0};
      now_[d].P = Eigen::Vector2d(k.measurement_sigma * k.measurement_sigma, v0 * v0).asDiagonal();
    }
    have_prev_ = false;
  } else {
    prev_ = now_;
    predicted_.resize(n);
    Eigen::Matrix2d F;
    F << 1, dt_s, 0, 1;
    for (int d = 0; d < n; ++d) {
      const KalmanGroupOptions& k = dof_noise_[d];
      Eigen::Matrix2d Q;
      const double q = k.accel_sigma * k.accel_sigma;
      Q << 0.25 * q * std::pow(dt_s, 4), 0.5 * q * std::pow(dt_s, 3), 0.5 * q * std::pow(dt_s, 3),
          q * dt_s * dt_s;
      DofState& p = predicted_[d];
      p.x = F * prev_[d].x;
      p.P = F * prev_[d].P * F.transpose() + Q;
      const double r = k.measurement_sigma * k.measurement_sigma;
      const Eigen::Vector2d K = p.P.col(0) / (p.P(0, 0) + r);
      now_[d].x = p.x + K * (dofs[d] - p.x[0]);
      now_[d].P = p.P - K * p.P.row(0);
    }
    have_prev_ = true;
  }
  last_ns_ = timestamp_ns;
  Eigen::VectorXd out(n);
  if (options_.lag_frames == 0) {
    for (int d = 0; d < n; ++d) out[d] = now_[d].x[0];
    return skeleton_.ClampToLimits(out);
  }
  // Lag 1: the previous pose, smoothed by this one (one RTS step):
  // x_prev|now = x_prev + C (x_now - x_predicted), C = P_prev F^T P_predicted^-1.
  const bool had_pending = pending_;
  pending_ = true;
  if (restarted) return restarted;
  if (!had_pending || !have_prev_) return std::nullopt;
  Eigen::Matrix2d Ft;
  Ft << 1, 0, dt_s, 1;
  for (int d = 0; d < n; ++d) {
    const Eigen::Matrix2d C = prev_[d].P * Ft * predicted_[d].P.inverse();
    out[d] = (prev_[d].x + C * (now_[d].x - predicted_[d].x))[0];
  }
  return skeleton_.ClampToLimits(out);
}

}  // namespace stagecap
