#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/joints.h"
#include "core/yaml_map.h"
#include "sim/builtin_scenarios.h"

namespace stagecap {
namespace {

Eigen::Vector3d Vec3(YamlMap& m, const std::string& key, const Eigen::Vector3d& def) {
  if (!m.Has(key)) {
    m.Get<std::string>(key, "");  // mark as known
    return def;
  }
  const auto v = m.Get<std::vector<double>>(key, {});
  if (v.size() != 3) m.Fail(key, "expected [x, y, z]");
  return {v[0], v[1], v[2]};
}

std::optional<Eigen::Vector3d> OptVec3(YamlMap& m, const std::string& key) {
  if (!m.Has(key)) {
    m.Get<std::string>(key, "");
    return std::nullopt;
  }
  return Vec3(m, key, Eigen::Vector3d::Zero());
}

void RequireFile(YamlMap& m, const std::string& key, const std::string& path) {
  if (!path.empty() && !std::filesystem::exists(path)) m.Fail(key, "file not found: " + path);
}

Light ParseLight(YamlMap& l) {
  Light light;
  const std::string type = l.Get<std::string>("type", "directional");
  if (type == "directional")
    light.type = Light::Type::kDirectional;
  else if (type == "point")
    light.type = Light::Type::kPoint;
  else if (type == "spot")
    light.type = Light::Type::kSpot;
  else
    l.Fail("type", "expected directional, point or spot, got '" + type + "'");
  light.color_rgb = Vec3(l, "color", light.color_rgb);
  light.intensity = l.Get("intensity", light.intensity);
  light.direction_world = Vec3(l, "direction", light.direction_world);
  light.position_world = Vec3(l, "position", light.position_world);
  light.range_m = l.Get("range_m", light.range_m);
  light.spot_inner_deg = l.Get("spot_inner_deg", light.spot_inner_deg);
  light.spot_outer_deg = l.Get("spot_outer_deg", light.spot_outer_deg);
  if (light.direction_world.norm() < 1e-9) l.Fail("direction", "must not be zero");
  if (light.intensity < 0) l.Fail("intensity", "must be >= 0");
  l.Finish();
  return light;
}

SurfaceSpec ParseSurface(YamlMap m, const SurfaceSpec& def) {
  SurfaceSpec s = def;
  s.pattern = m.Get("pattern", s.pattern);
  if (s.pattern != "plain" && s.pattern != "tiles" && s.pattern != "clutter" &&
      s.pattern != "image") {
    m.Fail("pattern", "expected plain, tiles, clutter or image, got '" + s.pattern + "'");
  }
  s.color = Vec3(m, "color", s.color);
  s.tile_m = m.Get("tile_m", s.tile_m);
  s.image = m.Get<std::string>("image", "");
  if (s.pattern == "image" && s.image.empty())
    m.Fail("image", "pattern 'image' needs an image path");
  RequireFile(m, "image", s.image);
  if (!(s.tile_m > 0)) m.Fail("tile_m", "must be positive");
  m.Finish();
  return s;
}

double Lerp(double a, double b, double w) { return a + w * (b - a); }

}  // namespace

Lighting ScenarioLighting::At(double t) const {
  Lighting out = base;
  if (!keyframes.empty()) {
    // Per attribute, the state at t: the last key at or before t, blended
    // towards the next key unless that one switches.
    auto value_at = [&](auto get, auto base_value) {
      using V = decltype(base_value);
      std::optional<std::pair<double, V>> prev, next;
      bool next_step = false;
      for (const LightingKeyframe& k : keyframes) {
        const auto v = get(k);
        if (!v) continue;
        if (k.t <= t) {
          prev = std::make_pair(k.t, *v);
        } else {
          next = std::make_pair(k.t, *v);
          next_step = k.step;
          break;
        }
      }
      if (!prev && !next) return base_value;
      // Before the first key that sets this attribute: the base value, fading
      // from t = 0 towards that key unless it switches.
      if (!prev) {
        if (next_step || next->first <= 0) return next_step ? base_value : next->second;
        prev = std::make_pair(0.0, base_value);
      }
      if (!next || next_step) return prev->second;
      const double w = (t - prev->first) / (next->first - prev->first);
      if constexpr (std::is_same_v<V, double>)
        return Lerp(prev->second, next->second, w);
      else
        return V(prev->second + w * (next->second - prev->second));
    };
    out.ambient_rgb =
        value_at([](const LightingKeyframe& k) { return k.ambient; }, base.ambient_rgb);
    for (size_t i = 0; i < out.lights.size(); ++i) {
      auto key = [i](const LightingKeyframe& k) {
        return i < k.lights.size() ? &k.lights[i] : nullptr;
      };
      Light& l = out.lights[i];
      l.color_rgb = value_at(
          [&](const LightingKeyframe& k) {
            auto p = key(k);
            return p ? p->color : std::nullopt;
          },
          l.color_rgb);
      l.position_world = value_at(
          [&](const LightingKeyframe& k) {
            auto p = key(k);
            return p ? p->position : std::nullopt;
          },
          l.position_world);
      l.direction_world = value_at(
          [&](const LightingKeyframe& k) {
            auto p = key(k);
            return p ? p->direction : std::nullopt;
          },
          l.direction_world);
      l.intensity = value_at(
          [&](const LightingKeyframe& k) {
            auto p = key(k);
            return p ? p->intensity : std::nullopt;
          },
          l.intensity);
    }
  }
  if (flicker_depth > 0 && flicker_hz > 0) {
    const double f = 1.0 - flicker_depth * (0.5 + 0.5 * std::sin(2 * M_PI * flicker_hz * t));
    if (flicker_light < 0) {
      out.ambient_rgb *= f;
      for (Light& l : out.lights) l.intensity *= f;
    } else if (flicker_light < static_cast<int>(out.lights.size())) {
      out.lights[flicker_light].intensity *= f;
    }
  }
  return out;
}

std::vector<std::string> BuiltinScenarioNames() {
  std::vector<std::string> names;
  for (const auto& s : kBuiltinScenarios) names.push_back(s.name);
  return names;
}

Scenario LoadScenario(const std::string& name_or_path) {
  for (const auto& s : kBuiltinScenarios) {
    if (name_or_path == s.name)
      return ParseScenario(s.yaml, std::string("config/scenarios/") + s.name + ".yaml");
  }
  if (!std::filesystem::exists(name_or_path)) {
    std::string names;
    for (const auto& n : BuiltinScenarioNames()) names += (names.empty() ? "" : ", ") + n;
    throw ConfigError(fmt::format("scenario '{}': no such file and not a built-in scenario ({})",
                                  name_or_path, names));
  }
  std::ifstream in(name_or_path);
  if (!in) throw ConfigError(fmt::format("{}: cannot open", name_or_path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseScenario(ss.str(), name_or_path);
}

Scenario ParseScenario(const std::string& text, const std::string& source) {
  YamlMap root = YamlMap::Parse(text, source);
  Scenario s;
  s.source = source;
  if (root.Required<int>("stagecap_scenario") != 1)
    root.Fail("stagecap_scenario", "unsupported version (expected 1)");
  s.name = root.Get<std::string>("name", std::filesystem::path(source).stem().string());
  s.description = root.Get<std::string>("description", "");
  s.frames = root.Get("frames", s.frames);
  if (s.frames < 1) root.Fail("frames", "must be >= 1");
  s.seed = root.Get<std::uint64_t>("seed", s.seed);

  {
    YamlMap c = root.Map("cameras");
    ScenarioCameras& k = s.cameras;
    k.count = c.Get("count", k.count);
    YamlMap ring = c.Map("ring");
    k.radius_m = ring.Get("radius_m", k.radius_m);
    k.height_m = ring.Get("height_m", k.height_m);
    k.start_angle_deg = ring.Get("start_angle_deg", k.start_angle_deg);
    k.look_at = Vec3(ring, "look_at", k.look_at);
    ring.Finish();
    k.calibration = c.Get<std::string>("calibration", "");
    RequireFile(c, "calibration", k.calibration);
    k.width = c.Get("width", k.width);
    k.height = c.Get("height", k.height);
    k.fps = c.Get("fps", k.fps);
    k.hfov_deg = c.Get("hfov_deg", k.hfov_deg);
    const auto d = c.Get<std::vector<double>>("distortion", {});
    if (!d.empty() && d.size() != 4 && d.size() != 5)
      c.Fail("distortion", "expected [k1, k2, p1, p2(, k3)]");
    std::copy(d.begin(), d.end(), k.distortion.begin());
    k.gain_spread = c.Get("gain_spread", k.gain_spread);
    k.white_balance_spread = c.Get("white_balance_spread", k.white_balance_spread);
    k.exposure = c.Get("exposure", k.exposure);
    k.timestamp_jitter_ms = c.Get("timestamp_jitter_ms", k.timestamp_jitter_ms);
    if (k.count < 1) c.Fail("count", "must be >= 1");
    if (k.width < 16 || k.height < 16) c.Fail("width", "image size must be at least 16x16");
    if (!(k.fps > 0)) c.Fail("fps", "must be positive");
    if (!(k.hfov_deg > 1 && k.hfov_deg < 170)) c.Fail("hfov_deg", "must be in (1, 170)");
    if (!(k.radius_m > 0)) c.Fail("ring", "radius_m must be positive");
    c.Finish();
  }
  {
    YamlMap a = root.Map("actor");
    s.actor = a.Get<std::string>("file", s.actor);
    s.actor_makehuman = a.Get<std::string>("makehuman", "");
    s.actor_colors = a.Get<std::string>("colors", "");
    if (s.actor != "default") RequireFile(a, "file", s.actor);
    RequireFile(a, "makehuman", s.actor_makehuman);
    a.Finish();
  }
  {
    YamlMap m = root.Map("motion");
    ScenarioMotion& k = s.motion;
    k.bvh = m.Required<std::string>("bvh");
    RequireFile(m, "bvh", k.bvh);
    k.joint_map = m.Get("joint_map", k.joint_map);
    k.scale = m.Get("scale", k.scale);
    k.start_s = m.Get("start_s", k.start_s);
    k.speed = m.Get("speed", k.speed);
    k.center = m.Get("center", k.center);
    YamlMap place = m.Map("place");
    k.place_x = place.Get("x", k.place_x);
    k.place_y = place.Get("y", k.place_y);
    k.yaw_deg = place.Get("yaw_deg", k.yaw_deg);
    place.Finish();
    if (!(k.speed > 0)) m.Fail("speed", "must be positive");
    m.Finish();
  }
  {
    YamlMap l = root.Map("lighting");
    ScenarioLighting& k = s.lighting;
    k.base.ambient_rgb = Vec3(l, "ambient", k.base.ambient_rgb);
    for (YamlMap& light : l.Sequence("lights")) k.base.lights.push_back(ParseLight(light));
    for (YamlMap& key : l.Sequence("keyframes")) {
      LightingKeyframe kf;
      kf.t = key.Required<double>("t");
      kf.step = key.Get("switch", false);
      kf.ambient = OptVec3(key, "ambient");
      std::vector<YamlMap> lights = key.Sequence("lights");
      if (lights.size() > k.base.lights.size()) {
        key.Fail("lights",
                 fmt::format("{} entries for {} lights", lights.size(), k.base.lights.size()));
      }
      for (YamlMap& lk : lights) {
        LightKey x;
        x.color = OptVec3(lk, "color");
        x.position = OptVec3(lk, "position");
        x.direction = OptVec3(lk, "direction");
        if (lk.Has("intensity"))
          x.intensity = lk.Get("intensity", 0.0);
        else
          lk.Get("intensity", 0.0);
        lk.Finish();
        kf.lights.push_back(x);
      }
      key.Finish();
      if (!k.keyframes.empty() && kf.t < k.keyframes.back().t)
        key.Fail("t", "keyframes must be in time order");
      k.keyframes.push_back(kf);
    }
    YamlMap f = l.Map("flicker");
    k.flicker_hz = f.Get("frequency_hz", 0.0);
    k.flicker_depth = f.Get("depth", 0.0);
    k.flicker_light = f.Get("light", -1);
    if (k.flicker_depth < 0 || k.flicker_depth > 1) f.Fail("depth", "must be in [0, 1]");
    if (k.flicker_light >= static_cast<int>(k.base.lights.size())) f.Fail("light", "no such light");
    f.Finish();
    l.Finish();
  }
  {
    YamlMap r = root.Map("room");
    s.room.size_m = Vec3(r, "size_m", s.room.size_m);
    SurfaceSpec floor_def;
    floor_def.pattern = "tiles";
    s.room.floor = ParseSurface(r.Map("floor"), floor_def);
    s.room.walls = ParseSurface(r.Map("walls"), SurfaceSpec{});
    if (s.room.size_m.minCoeff() <= 0) r.Fail("size_m", "must be positive");
    r.Finish();
  }
  for (YamlMap& d : root.Sequence("distractors")) {
    ScenarioDistractor x;
    x.type = d.Get("type", x.type);
    if (x.type != "box" && x.type != "bystander")
      d.Fail("type", "expected box or bystander, got '" + x.type + "'");
    x.size_m = Vec3(d, "size_m", x.size_m);
    SurfaceSpec def;
    def.pattern = "clutter";
    def.color = Eigen::Vector3d(0.7, 0.3, 0.2);
    x.surface = ParseSurface(d.Map("surface"), def);
    YamlMap path = d.Map("path");
    x.center = Vec3(path, "center", x.center);
    x.radius_m = path.Get("radius_m", x.radius_m);
    x.period_s = path.Get("period_s", x.period_s);
    x.phase_deg = path.Get("phase_deg", x.phase_deg);
    if (!(x.period_s > 0)) path.Fail("period_s", "must be positive");
    path.Finish();
    x.bvh = d.Get<std::string>("bvh", "");
    RequireFile(d, "bvh", x.bvh);
    x.joint_map = d.Get<std::string>("joint_map", "");
    x.start_s = d.Get("start_s", x.start_s);
    x.colors = d.Get("colors", x.colors);
    if (x.size_m.minCoeff() <= 0) d.Fail("size_m", "must be positive");
    d.Finish();
    s.distractors.push_back(x);
  }
  {
    YamlMap b = root.Map("motion_blur");
    s.motion_blur.samples = b.Get("samples", s.motion_blur.samples);
    s.motion_blur.shutter = b.Get("shutter", s.motion_blur.shutter);
    if (s.motion_blur.samples < 1 || s.motion_blur.samples > 16)
      b.Fail("samples", "must be in [1, 16]");
    if (!(s.motion_blur.shutter > 0 && s.motion_blur.shutter <= 1))
      b.Fail("shutter", "must be in (0, 1]");
    b.Finish();
  }
  {
    YamlMap n = root.Map("noise");
    s.noise.read_sigma_dn = n.Get("read_sigma_dn", 0.0);
    s.noise.shot_gain = n.Get("shot_gain", 0.0);
    n.Finish();
  }
  {
    YamlMap d = root.Map("detections");
    ScenarioDetections& k = s.detections;
    k.sigma_px = d.Get("sigma_px", k.sigma_px);
    k.outlier_prob = d.Get("outlier_prob", k.outlier_prob);
    k.swap_prob = d.Get("swap_prob", k.swap_prob);
    k.miss_prob = d.Get("miss_prob", k.miss_prob);
    k.occluded_sigma_scale = d.Get("occluded_sigma_scale", k.occluded_sigma_scale);
    k.occluded_confidence = d.Get("occluded_confidence", k.occluded_confidence);
    for (double p : {k.outlier_prob, k.swap_prob, k.miss_prob}) {
      if (p < 0 || p > 1) d.Fail("outlier_prob", "probabilities must be in [0, 1]");
    }
    for (YamlMap& m : d.Sequence("dropouts")) {
      ScenarioDetections::Dropout o;
      o.cameras = m.Get<std::vector<int>>("cameras", {});
      for (int c : o.cameras)
        if (c < 0 || c >= s.cameras.count) m.Fail("cameras", fmt::format("no camera {}", c));
      o.joints = m.Get<std::vector<std::string>>("joints", {});
      for (const std::string& j : o.joints)
        if (!CanonicalJointFromName(j)) m.Fail("joints", fmt::format("unknown joint '{}'", j));
      o.from_s = m.Required<double>("from_s");
      o.to_s = m.Required<double>("to_s");
      if (o.to_s <= o.from_s) m.Fail("to_s", "must be after from_s");
      m.Finish();
      k.dropouts.push_back(o);
    }
    d.Finish();
  }
  root.Finish();
  return s;
}

}  // namespace stagecap
