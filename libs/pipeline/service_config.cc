#include "pipeline/service_config.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/options.h"
#include "core/yaml_map.h"
#include "io/session.h"
#include "tracking/detector_offsets.h"

namespace stagecap {

namespace {

ReplayPacing ParsePacing(YamlMap& m, const std::string& key, ReplayPacing def) {
  const std::string v =
      m.Get<std::string>(key, def == ReplayPacing::kRecorded ? "recorded" : "consumer");
  if (v == "recorded") return ReplayPacing::kRecorded;
  if (v == "consumer") return ReplayPacing::kConsumer;
  m.Fail(key, fmt::format("unknown pacing '{}' (recorded, consumer)", v));
}

}  // namespace

void UseReplaySession(ServiceConfig& config, const std::filesystem::path& session,
                      const ReplayOptions& replay) {
  SessionReader reader(session);  // validates; throws naming the session
  config.replay_session = session;
  config.studio.cameras.clear();
  config.studio.calibration = session / "calibration.toml";
  config.studio.group.sync.fps = reader.info().fps;
  // The cameras of a session share frame numbers: match by frame id (a
  // consumer-paced replay delivers at irregular host times, which would
  // confuse matching by timestamp).
  config.studio.group.sync.policy = SyncPolicy::kFrameId;
  // One numbering for all: a camera whose first frame comes late (its
  // decoder stalled) still joins frame k to frame k of the others.
  config.studio.group.sync.shared_frame_ids = true;
  // Their recorded timestamps are one clock already (estimating per-camera
  // offsets from the delivery times would place the cameras' first frames in
  // different slots when they decode at different speeds).
  config.studio.group.sync.estimate_clock_offsets = false;
  // As fast as the consumer takes them: a late view is a slow decoder, not a
  // lost camera (a replay camera that fails is marked lost and not waited
  // for); wait for it longer than a live deadline would. 300 periods (10 s at
  // 30 fps): CI under load stalled a decoder's first frame for 2.1 s, past
  // the 60 periods this was.
  // And never drop: a consumer-paced replay hands the next frameset over as
  // soon as the last is taken, so dropping would discard frames as fast as
  // they decode (60 frames of the demo: 57 dropped).
  if (replay.pacing == ReplayPacing::kConsumer) {
    config.studio.group.sync.deadline_periods =
        std::max(config.studio.group.sync.deadline_periods, 300.0);
    config.pipeline.when_behind = WhenBehind::kWait;
  }
  for (const Camera& cam : reader.cameras()) {
    CameraConfig c;
    c.name = cam.name;
    c.backend = "replay";
    c.id = cam.name;
    c.session = session;
    c.replay = replay;
    c.stream.width = cam.width;
    c.stream.height = cam.height;
    c.stream.fps = reader.info().fps;
    config.studio.cameras.push_back(c);
  }
  if (!config.actor && std::filesystem::exists(session / "actor/actor.yaml"))
    config.actor = session / "actor/actor.yaml";
}

ServiceConfig ParseServiceConfig(const std::string& yaml, const std::string& source,
                                 const std::filesystem::path& base_dir,
                                 const std::optional<std::filesystem::path>& replay_session) {
  YamlMap root = YamlMap::Parse(yaml, source);
  ServiceConfig c;
  const bool replay = root.Has("replay") || replay_session.has_value();
  // A replay runs at the session's rate unless sync.fps says otherwise.
  const bool fps_given = root.Map("sync").Has("fps");
  c.studio = ReadStudioConfig(root, source, base_dir, /*require_cameras=*/!replay);
  if (root.Has("replay") && !c.studio.cameras.empty())
    root.Fail("cameras", "give either `replay` or `cameras`, not both");
  if (root.Has("actor")) c.actor = base_dir / root.Get<std::string>("actor", "");
  root.Get<std::string>("actor", "");

  YamlMap p = root.Map("pipeline");
  TrackerOptions& t = c.pipeline.tracker;
  const std::string method = p.Get<std::string>("method", "full");
  try {
    t.method = ParseTrackingMethod(method);
  } catch (const std::exception&) {
    p.Fail("method", fmt::format("unknown method '{}' (bt, bt_det, full)", method));
  }
  t.rounds = p.Get("rounds", t.rounds);
  if (t.rounds < 1) p.Fail("rounds", "must be >= 1");
  t.next_round_min_shift_m = p.Get("next_round_shift_m", t.next_round_min_shift_m);
  if (t.next_round_min_shift_m < 0) p.Fail("next_round_shift_m", "must be >= 0");
  t.iterations = p.Get("iterations", t.iterations);
  if (t.iterations < 1) p.Fail("iterations", "must be >= 1");
  const std::string det = p.Get<std::string>("detections", "session");
  if (det == "session")
    c.detections = DetectionSource::kSession;
  else if (det == "blazepose")
    c.detections = DetectionSource::kBlazePose;
  else if (det == "external")
    c.detections = DetectionSource::kExternal;
  else if (det == "none")
    c.detections = DetectionSource::kNone;
  else
    p.Fail("detections",
           fmt::format("unknown detections '{}' (session, blazepose, external, none)", det));
  c.blazepose_model = p.Get<std::string>("model", c.blazepose_model);
  if (c.blazepose_model != "lite" && c.blazepose_model != "full" && c.blazepose_model != "heavy")
    p.Fail("model", fmt::format("unknown model '{}' (lite, full, heavy)", c.blazepose_model));
  if (p.Has("model_dir")) c.blazepose_model_dir = base_dir / p.Get<std::string>("model_dir", "");
  p.Get<std::string>("model_dir", "");
  c.external_endpoint = p.Get<std::string>("external_endpoint", c.external_endpoint);
  c.external_timeout_ms = p.Get("external_timeout_ms", c.external_timeout_ms);
  if (c.external_timeout_ms < 0) p.Fail("external_timeout_ms", "must be >= 0");
  if (p.Has("detection_offsets")) {
    const std::filesystem::path f = base_dir / p.Get<std::string>("detection_offsets", "");
    try {
      t.detection_offsets_m = LoadDetectorOffsets(f);
    } catch (const std::exception& e) {
      p.Fail("detection_offsets", e.what());
    }
  }
  p.Get<std::string>("detection_offsets", "");
  // BlazePose runs every frame unless it is slower than the frame period;
  // recorded and external detections cost nothing to look up.
  const bool budget_given = p.Has("detection_budget_ms");
  c.pipeline.detection_budget_ms = p.Get("detection_budget_ms", 0.0);
  if (c.pipeline.detection_budget_ms < 0) p.Fail("detection_budget_ms", "must be >= 0");
  c.pipeline.stale_confidence = p.Get("stale_confidence", c.pipeline.stale_confidence);
  if (!(c.pipeline.stale_confidence > 0 && c.pipeline.stale_confidence <= 1))
    p.Fail("stale_confidence", "must be in (0, 1]");
  c.pipeline.max_in_flight = p.Get("max_in_flight", c.pipeline.max_in_flight);
  if (c.pipeline.max_in_flight < 1) p.Fail("max_in_flight", "must be >= 1");
  c.pipeline.drop_after_ms = p.Get("drop_after_ms", c.pipeline.drop_after_ms);
  if (!(c.pipeline.drop_after_ms >= 0)) p.Fail("drop_after_ms", "must be >= 0");
  const std::string behind = p.Get<std::string>("when_behind", "drop");
  if (behind == "drop")
    c.pipeline.when_behind = WhenBehind::kDrop;
  else if (behind == "wait")
    c.pipeline.when_behind = WhenBehind::kWait;
  else
    p.Fail("when_behind", fmt::format("unknown value '{}' (drop, wait)", behind));
  p.Finish();

  YamlMap pub = root.Map("publish");
  c.publish.endpoint = pub.Get<std::string>("endpoint", c.publish.endpoint);
  c.topic = pub.Get<std::string>("topic", "");
  c.publish.send_hwm = pub.Get("send_hwm", c.publish.send_hwm);
  if (c.publish.send_hwm < 1) pub.Fail("send_hwm", "must be >= 1");
  c.publish.header_interval_s = pub.Get("header_interval_s", c.publish.header_interval_s);
  if (c.publish.header_interval_s <= 0) pub.Fail("header_interval_s", "must be > 0");
  c.publish.curve_secret_key = pub.Get<std::string>("curve_secret_key", "");
  if (!c.publish.curve_secret_key.empty() && c.publish.curve_secret_key.size() != 40)
    pub.Fail("curve_secret_key", "expected a Z85 key of 40 characters (stagecap keygen)");
  if (!IsLocalEndpoint(c.publish.endpoint) && c.publish.curve_secret_key.empty())
    pub.Fail("endpoint", fmt::format("'{}' is not a loopback address: binding it requires "
                                     "publish.curve_secret_key (CURVE; stagecap keygen)",
                                     c.publish.endpoint));
  if (pub.Has("vmc")) {
    YamlMap v = pub.Map("vmc");
    VmcOptions vo;
    vo.host = v.Get<std::string>("host", vo.host);
    if (vo.host.empty()) v.Fail("host", "must not be empty");
    vo.port = v.Get("port", vo.port);
    if (vo.port < 1 || vo.port > 65535) v.Fail("port", "must be in 1..65535");
    vo.rate_hz = v.Get("rate_hz", vo.rate_hz);
    if (vo.rate_hz < 0) v.Fail("rate_hz", "must be >= 0 (0 = every frame)");
    v.Finish();
    c.vmc = vo;
  }
  pub.Map("vmc");  // a bare `vmc:` (null) is no VMC output, not an unknown key
  pub.Finish();

  YamlMap sm = root.Map("smoothing");
  c.smoothing_enabled = sm.Get("enabled", c.smoothing_enabled);
  ReadPoseFilterOptions(sm, &c.smoothing);
  sm.Finish();

  YamlMap ctl = root.Map("control");
  c.control.endpoint = ctl.Get<std::string>("endpoint", c.control.endpoint);
  if (!c.control.endpoint.empty() && !IsLocalEndpoint(c.control.endpoint))
    ctl.Fail("endpoint",
             fmt::format("'{}': the control socket binds to loopback only", c.control.endpoint));
  ctl.Finish();

  if (root.Has("monitor")) {
    YamlMap mo = root.Map("monitor");
    MonitorOptions o;
    o.listen = mo.Get<std::string>("listen", o.listen);
    try {
      if (!IsLoopbackListen(o.listen) && !mo.Has("token"))
        mo.Fail("listen", fmt::format("'{}' is not a loopback address: it requires monitor.token",
                                      o.listen));
    } catch (const std::invalid_argument& e) {
      mo.Fail("listen", e.what());
    }
    o.token = mo.Get<std::string>("token", "");
    if (mo.Has("token") && o.token.size() < 16)
      mo.Fail("token", "use at least 16 characters (e.g. `stagecap keygen`'s secret key)");
    o.thumbnail_fps = mo.Get("thumbnail_fps", o.thumbnail_fps);
    if (!(o.thumbnail_fps > 0)) mo.Fail("thumbnail_fps", "must be > 0");
    o.thumbnail_width = mo.Get("thumbnail_width", o.thumbnail_width);
    if (o.thumbnail_width < 16) mo.Fail("thumbnail_width", "must be >= 16");
    o.jpeg_quality = mo.Get("jpeg_quality", o.jpeg_quality);
    if (o.jpeg_quality < 10 || o.jpeg_quality > 100) mo.Fail("jpeg_quality", "must be in 10..100");
    o.frame_rate_hz = mo.Get("frame_rate_hz", o.frame_rate_hz);
    if (!(o.frame_rate_hz > 0)) mo.Fail("frame_rate_hz", "must be > 0");
    o.recordings_dir = (base_dir / mo.Get<std::string>("recordings_dir", o.recordings_dir)).string();
    mo.Finish();
    c.monitor = o;
  }
  root.Map("monitor");  // a bare `monitor:` (null) is no monitor

  c.status_interval_s = root.Get("status_interval_s", c.status_interval_s);
  if (c.status_interval_s <= 0) root.Fail("status_interval_s", "must be > 0");
  c.exit_at_end = root.Get("exit_at_end", c.exit_at_end);

  if (replay) {
    YamlMap r = root.Map("replay");
    const std::filesystem::path session =
        replay_session ? *replay_session : base_dir / r.Required<std::string>("session");
    r.Get<std::string>("session", "");
    ReplayOptions ro;
    ro.pacing = ParsePacing(r, "pacing", ReplayPacing::kRecorded);
    ro.speed = r.Get("speed", 1.0);
    if (ro.speed <= 0) r.Fail("speed", "must be > 0");
    ro.loop = r.Get("loop", false);
    ro.preload = r.Get("preload", false);
    c.replay_start_delay_s = r.Get("start_delay_s", c.replay_start_delay_s);
    if (c.replay_start_delay_s < 0) r.Fail("start_delay_s", "must be >= 0");
    ro.preload_max_mb = r.Get("preload_max_mb", ro.preload_max_mb);
    if (ro.preload_max_mb <= 0) r.Fail("preload_max_mb", "must be > 0");
    r.Finish();
    const double fps = c.studio.group.sync.fps;
    try {
      UseReplaySession(c, session, ro);
    } catch (const std::exception& e) {
      if (replay_session) throw;
      r.Fail("session", e.what());
    }
    if (fps_given) c.studio.group.sync.fps = fps;
  }
  if (!budget_given && c.detections == DetectionSource::kBlazePose)
    c.pipeline.detection_budget_ms = 1000.0 / c.studio.group.sync.fps;
  if (root.Has("nodes")) {
    YamlMap nm = root.Map("nodes");
    NodesConfig n;
    YamlMap f = nm.Map("fusion");
    n.endpoint = f.Get<std::string>("endpoint", n.endpoint);
    n.segment_timeout_ms = f.Get("segment_timeout_ms", n.segment_timeout_ms);
    if (!(n.segment_timeout_ms > 0)) f.Fail("segment_timeout_ms", "must be > 0");
    n.node_timeout_s = f.Get("node_timeout_s", n.node_timeout_s);
    if (!(n.node_timeout_s > 0)) f.Fail("node_timeout_s", "must be > 0");
    n.curve_secret_key = f.Get<std::string>("curve_secret_key", "");
    n.curve_public_key = f.Get<std::string>("curve_public_key", "");
    for (const char* key : {"curve_secret_key", "curve_public_key"}) {
      const std::string& k =
          std::string(key) == "curve_secret_key" ? n.curve_secret_key : n.curve_public_key;
      if (!k.empty() && k.size() != 40)
        f.Fail(key, "expected a Z85 key of 40 characters (stagecap keygen)");
    }
    if (!IsLocalEndpoint(n.endpoint) && (n.curve_secret_key.empty() || n.curve_public_key.empty()))
      f.Fail("endpoint", fmt::format("'{}' is not a loopback address: the node link requires "
                                     "CURVE (curve_secret_key and curve_public_key, stagecap "
                                     "keygen)",
                                     n.endpoint));
    f.Finish();
    for (YamlMap& cm : nm.Sequence("capture")) {
      CaptureNodeConfig cn;
      cn.name = cm.Required<std::string>("name");
      if (cn.name.empty() || cn.name == "fusion")
        cm.Fail("name", fmt::format("'{}' cannot name a capture node", cn.name));
      if (n.Find(cn.name)) cm.Fail("name", fmt::format("a second capture node '{}'", cn.name));
      cn.cameras = cm.Required<std::vector<std::string>>("cameras");
      if (cn.cameras.empty()) cm.Fail("cameras", "a capture node needs at least one camera");
      for (const std::string& cam : cn.cameras) {
        const bool known = std::any_of(c.studio.cameras.begin(), c.studio.cameras.end(),
                                       [&](const CameraConfig& k) { return k.name == cam; });
        if (!known) cm.Fail("cameras", fmt::format("unknown camera '{}'", cam));
        if (const CaptureNodeConfig* other = n.OwnerOf(cam))
          cm.Fail("cameras", fmt::format("camera '{}' is already on node '{}'", cam, other->name));
        if (std::count(cn.cameras.begin(), cn.cameras.end(), cam) > 1)
          cm.Fail("cameras", fmt::format("camera '{}' listed twice", cam));
      }
      cn.frame_buffer = cm.Get("frame_buffer", cn.frame_buffer);
      if (cn.frame_buffer < 2) cm.Fail("frame_buffer", "must be >= 2");
      cm.Finish();
      n.capture.push_back(std::move(cn));
    }
    if (n.capture.empty()) nm.Fail("capture", "list at least one capture node");
    nm.Finish();
    c.nodes = std::move(n);
  }
  root.Map("nodes");
  const std::string role = root.Get<std::string>("role", "single");
  const std::string node = root.Get<std::string>("node", "");
  SetNodeRole(c, role, node, source);
  root.Finish();
  return c;
}

const char* NodeRoleName(NodeRole r) {
  switch (r) {
    case NodeRole::kSingle:
      return "single";
    case NodeRole::kCapture:
      return "capture";
    case NodeRole::kFusion:
      return "fusion";
  }
  return "?";
}

const CaptureNodeConfig* NodesConfig::OwnerOf(const std::string& camera) const {
  for (const CaptureNodeConfig& n : capture) {
    if (std::find(n.cameras.begin(), n.cameras.end(), camera) != n.cameras.end()) return &n;
  }
  return nullptr;
}

const CaptureNodeConfig* NodesConfig::Find(const std::string& node) const {
  for (const CaptureNodeConfig& n : capture) {
    if (n.name == node) return &n;
  }
  return nullptr;
}

void SetNodeRole(ServiceConfig& c, const std::string& role, const std::string& node,
                 const std::string& source) {
  auto fail = [&](const std::string& what) {
    throw ConfigError(fmt::format("{}: {}", source, what));
  };
  if (!role.empty()) {
    if (role == "single")
      c.role = NodeRole::kSingle;
    else if (role == "capture")
      c.role = NodeRole::kCapture;
    else if (role == "fusion")
      c.role = NodeRole::kFusion;
    else
      fail(fmt::format("unknown role '{}' (single, capture, fusion)", role));
  }
  if (!node.empty()) c.node = node;
  if (c.role == NodeRole::kSingle) return;
  if (!c.nodes) fail(fmt::format("role {} needs a `nodes` section", NodeRoleName(c.role)));
  if (c.role == NodeRole::kCapture) {
    if (c.node.empty()) fail("role capture needs the node's name (node: NAME, or --node)");
    if (!c.nodes->Find(c.node)) fail(fmt::format("no capture node '{}' in nodes.capture", c.node));
  }
  if (c.role == NodeRole::kFusion) {
    for (const CameraConfig& cam : c.studio.cameras) {
      if (!c.nodes->OwnerOf(cam.name))
        fail(fmt::format("camera '{}' is on no capture node (nodes.capture)", cam.name));
    }
    // The colour methods' SoG needs the images, which stay on the capture nodes.
    if (c.pipeline.tracker.method != TrackingMethod::kFull)
      fail(fmt::format("role fusion runs the full method only (pipeline.method is {})",
                       TrackingMethodName(c.pipeline.tracker.method)));
  }
}

ServiceConfig LoadServiceConfig(const std::filesystem::path& path,
                                const std::optional<std::filesystem::path>& replay_session) {
  std::ifstream in(path);
  if (!in) throw ConfigError(fmt::format("{}: cannot read", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseServiceConfig(ss.str(), path.string(), path.parent_path(), replay_session);
}

}  // namespace stagecap
