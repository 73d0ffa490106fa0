#include "acquisition/studio_config.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "acquisition/aravis_camera.h"
#include "acquisition/v4l2_camera.h"
#include "core/calibration_io.h"
#include "core/options.h"
#include "core/yaml_map.h"

namespace stagecap {

namespace {

void ReadStream(YamlMap& m, StreamConfig& s) {
  if (m.Has("format")) {
    const std::string f = m.Get<std::string>("format", "");
    const auto pf = ParsePixelFormat(f);
    if (!pf)
      m.Fail("format", fmt::format("unknown pixel format '{}' (Mono8, BayerRG8, BayerGR8, "
                                   "BayerGB8, BayerBG8, RGB8, BGR8, YUYV, MJPEG)",
                                   f));
    s.pixel_format = *pf;
  } else {
    m.Get<std::string>("format", "");
  }
  s.width = m.Get("width", s.width);
  s.height = m.Get("height", s.height);
  if (m.Has("offset")) {
    const auto o = m.Get<std::vector<int>>("offset", {});
    if (o.size() != 2) m.Fail("offset", "expected [x, y]");
    s.offset_x = o[0];
    s.offset_y = o[1];
  } else {
    m.Get<std::vector<int>>("offset", {});
  }
  s.fps = m.Get("fps", s.fps);
  s.num_buffers = m.Get("buffers", s.num_buffers);
  s.loss_timeout_s = m.Get("loss_timeout_s", s.loss_timeout_s);
  s.ptp = m.Get("ptp", s.ptp);
  if (m.Has("exposure_us")) s.controls.exposure_us = m.Get("exposure_us", 0.0);
  m.Get("exposure_us", 0.0);
  if (m.Has("gain_db")) s.controls.gain_db = m.Get("gain_db", 0.0);
  m.Get("gain_db", 0.0);
  const std::string trig = m.Get<std::string>("trigger", TriggerModeName(s.trigger));
  const auto t = ParseTriggerMode(trig);
  if (!t)
    m.Fail("trigger", fmt::format("unknown trigger '{}' (free_run, software, hardware)", trig));
  s.trigger = *t;
  s.trigger_line = m.Get("trigger_line", s.trigger_line);
}

void CheckStream(YamlMap& m, const StreamConfig& s) {
  if (!s.Check()) {
    try {
      ThrowIfInvalid(s, "camera settings");
    } catch (const OptionsError& e) {
      m.Fail("name", e.what());
    }
  }
}

}  // namespace

StudioConfig ParseStudioConfig(const std::string& yaml, const std::string& source,
                               const std::filesystem::path& base_dir) {
  YamlMap root = YamlMap::Parse(yaml, source);
  StudioConfig c = ReadStudioConfig(root, source, base_dir, /*require_cameras=*/true);
  root.Finish();
  return c;
}

StudioConfig ReadStudioConfig(YamlMap& root, const std::string& source,
                              const std::filesystem::path& base_dir, bool require_cameras) {
  StudioConfig c;
  c.source = source;
  YamlMap studio = root.Map("studio");
  c.name = studio.Get("name", c.name);
  studio.Finish();
  if (root.Has("calibration")) c.calibration = base_dir / root.Get<std::string>("calibration", "");
  root.Get<std::string>("calibration", "");

  YamlMap sync = root.Map("sync");
  SynchronizerOptions& so = c.group.sync;
  const std::string policy = sync.Get<std::string>("policy", SyncPolicyName(so.policy));
  const auto p = ParseSyncPolicy(policy);
  if (!p) sync.Fail("policy", fmt::format("unknown policy '{}' (timestamp, frame_id)", policy));
  so.policy = *p;
  so.fps = sync.Get("fps", so.fps);
  so.tolerance_periods = sync.Get("tolerance_periods", so.tolerance_periods);
  so.deadline_periods = sync.Get("deadline_periods", so.deadline_periods);
  so.queue_capacity = sync.Get("queue_capacity", so.queue_capacity);
  so.max_pending = sync.Get("max_pending", so.max_pending);
  so.estimate_clock_offsets = sync.Get("estimate_clock_offsets", so.estimate_clock_offsets);
  if (!so.Check()) {
    try {
      ThrowIfInvalid(so, "sync");
    } catch (const OptionsError& e) {
      sync.Fail("fps", e.what());
    }
  }
  sync.Finish();
  c.group.reconnect_interval_s = root.Get("reconnect_interval_s", c.group.reconnect_interval_s);
  if (c.group.reconnect_interval_s <= 0) root.Fail("reconnect_interval_s", "must be > 0");

  YamlMap rec = root.Map("recording");
  const std::string codec = rec.Get<std::string>("codec", VideoCodecName(c.recording.codec));
  try {
    c.recording.codec = ParseVideoCodec(codec);
  } catch (const std::exception&) {
    rec.Fail("codec", fmt::format("unknown codec '{}' (huffyuv, ffv1, mjpg)", codec));
  }
  c.recording.writer_queue = rec.Get("writer_queue", c.recording.writer_queue);
  if (c.recording.writer_queue < 1) rec.Fail("writer_queue", "must be >= 1");
  c.recording.checkpoint_s = rec.Get("checkpoint_s", c.recording.checkpoint_s);
  if (c.recording.checkpoint_s <= 0) rec.Fail("checkpoint_s", "must be > 0");
  rec.Finish();

  StreamConfig defaults;
  defaults.fps = so.fps;
  YamlMap d = root.Map("defaults");
  ReadStream(d, defaults);
  d.Finish();

  std::set<std::string> names;
  for (YamlMap& m : root.Sequence("cameras")) {
    CameraConfig cam;
    cam.name = m.Required<std::string>("name");
    if (!names.insert(cam.name).second)
      m.Fail("name", fmt::format("duplicate camera '{}'", cam.name));
    cam.backend = m.Required<std::string>("backend");
    if (cam.backend != "aravis" && cam.backend != "v4l2" && cam.backend != "replay")
      m.Fail("backend", fmt::format("unknown backend '{}' (aravis, v4l2, replay)", cam.backend));
    cam.id = m.Get<std::string>("id", cam.backend == "replay" ? cam.name : "");
    if (cam.id.empty()) m.Fail("id", "missing required key");
    if (cam.backend == "replay") {
      cam.session = base_dir / m.Required<std::string>("session");
      const std::string pacing = m.Get<std::string>("pacing", "recorded");
      if (pacing == "recorded")
        cam.replay.pacing = ReplayPacing::kRecorded;
      else if (pacing == "consumer")
        cam.replay.pacing = ReplayPacing::kConsumer;
      else
        m.Fail("pacing", fmt::format("unknown pacing '{}' (recorded, consumer)", pacing));
      cam.replay.loop = m.Get("loop", false);
      cam.replay.speed = m.Get("speed", 1.0);
      if (cam.replay.speed <= 0) m.Fail("speed", "must be > 0");
    }
    cam.stream = defaults;
    ReadStream(m, cam.stream);
    CheckStream(m, cam.stream);
    m.Finish();
    c.cameras.push_back(std::move(cam));
  }
  if (c.cameras.empty() && require_cameras) root.Fail("cameras", "at least one camera is needed");
  return c;
}

StudioConfig LoadStudioConfig(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(fmt::format("{}: cannot read", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseStudioConfig(ss.str(), path.string(), path.parent_path());
}

std::unique_ptr<CameraDevice> MakeCameraDevice(const CameraConfig& camera) {
  if (camera.backend == "aravis") return std::make_unique<AravisCamera>(camera.name, camera.id);
  if (camera.backend == "v4l2") return std::make_unique<V4l2Camera>(camera.name, camera.id);
  if (camera.backend == "replay")
    return std::make_unique<ReplayCamera>(camera.name, camera.session, camera.id, camera.replay);
  throw ConfigError(fmt::format("camera '{}': unknown backend '{}'", camera.name, camera.backend));
}

std::vector<GroupCamera> MakeGroupCameras(const StudioConfig& config) {
  std::vector<GroupCamera> out;
  // Replay cameras of one session share a timeline.
  // ... and start together (the first frames of all in the same framesets).
  std::map<std::filesystem::path, std::shared_ptr<std::atomic<TimestampNs>>> epochs;
  std::map<std::filesystem::path, std::shared_ptr<ReplayStartGate>> gates;
  for (const CameraConfig& c : config.cameras) {
    if (c.backend != "replay" || c.replay.gate) continue;
    auto& g = gates[c.session];
    if (!g) {
      g = std::make_shared<ReplayStartGate>();
      g->expected = 0;
    }
    ++g->expected;
    // Preloading cameras decode their session while opening, one after
    // another, before the last one starts: give them time (about 4 ms per
    // VGA frame; 2048 MB is about 2300 VGA frames per camera).
    if (c.replay.preload) g->timeout_s = std::max(g->timeout_s, 300.0);
  }
  for (const CameraConfig& config_camera : config.cameras) {
    CameraConfig c = config_camera;
    if (c.backend == "replay" && !c.replay.epoch) {
      auto& e = epochs[c.session];
      if (!e) e = std::make_shared<std::atomic<TimestampNs>>(0);
      c.replay.epoch = e;
    }
    if (c.backend == "replay" && !c.replay.gate) c.replay.gate = gates[c.session];
    GroupCamera g;
    g.device = MakeCameraDevice(c);
    g.config = c.stream;
    out.push_back(std::move(g));
  }
  return out;
}

std::vector<Camera> StudioCameras(const StudioConfig& config) {
  std::vector<Camera> out;
  std::vector<Camera> calib;
  if (config.calibration) calib = ReadCalibration(*config.calibration);
  for (const CameraConfig& c : config.cameras) {
    if (config.calibration) {
      auto it = std::find_if(calib.begin(), calib.end(),
                             [&](const Camera& k) { return k.name == c.name; });
      if (it == calib.end())
        throw ConfigError(fmt::format("{}: camera '{}' is not in the calibration {}",
                                      config.source.string(), c.name,
                                      config.calibration->string()));
      if (it->width != c.stream.width || it->height != c.stream.height)
        throw ConfigError(fmt::format("{}: camera '{}' is configured {}x{} but calibrated {}x{}",
                                      config.source.string(), c.name, c.stream.width,
                                      c.stream.height, it->width, it->height));
      out.push_back(*it);
    } else {
      Camera k;
      k.name = c.name;
      k.width = c.stream.width;
      k.height = c.stream.height;
      k.fx = k.fy = c.stream.width;
      k.cx = (c.stream.width - 1) / 2.0;
      k.cy = (c.stream.height - 1) / 2.0;
      out.push_back(k);
    }
  }
  return out;
}

}  // namespace stagecap
