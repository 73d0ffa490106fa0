// stagecap sub --endpoint E [--topic ACTOR] [--jsonl FILE] [--bvh FILE]
//              [--frames N] [--duration S] [--idle-timeout S] [--server-key Z85] [--quiet]
// stagecap export-bvh --poses FILE --out FILE [--actor FILE | --skeleton FILE] [--fps F]
// stagecap ctl --endpoint E COMMAND [--dir DIR]      (stagecapd's control socket)
// stagecap keygen                                     (a CURVE key pair for publish)
// stagecap vmc --endpoint E --to HOST:PORT [--rate HZ] [--topic ACTOR] [--frames N]
//              [--duration S] [--idle-timeout S] [--server-key Z85]  (the stream as VMC)
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <fstream>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include "body/actor.h"
#include "body/skeleton_bvh.h"
#include "io/pose_jsonl.h"
#include "pipeline/control.h"
#include "pipeline/stream_codec.h"
#include "pipeline/subscriber.h"
#include "pipeline/vmc.h"
#include "pipeline/vmc_sender.h"
#include "tools/stagecap/commands.h"
#include "tracking/skeleton_fit.h"

namespace stagecap::cli {
namespace {

namespace fs = std::filesystem;
namespace pb = stream::v1;

std::atomic<bool> g_interrupted{false};

struct SubArgs {
  std::string endpoint = "tcp://127.0.0.1:5555", topic, jsonl, bvh, server_key;
  std::int64_t frames = 0;
  double duration_s = 0, idle_timeout_s = 0;
  bool quiet = false;
};

std::string JointText(const pb::StreamHeader& h, const pb::SkeletonFrame& f,
                      const std::string& name) {
  for (int k = 0; k < h.canonical_joints_size() && k < f.canonical_size(); ++k) {
    if (h.canonical_joints(k) == name)
      return fmt::format("{} ({:+.2f} {:+.2f} {:+.2f})", name, f.canonical(k).x(),
                         f.canonical(k).y(), f.canonical(k).z());
  }
  return name + " -";
}

// The stream commands' common start: a subscription (CURVE with a server
// key), SIGINT / SIGTERM ending the receive loop.
SubscriberOptions StreamSubscription(const std::string& endpoint, const std::string& topic,
                                     const std::string& server_key) {
  SubscriberOptions so;
  so.endpoint = endpoint;
  so.topic = topic;
  so.server_public_key = server_key;
  std::signal(SIGINT, [](int) { g_interrupted.store(true); });
  std::signal(SIGTERM, [](int) { g_interrupted.store(true); });
  return so;
}

// When a receive loop ends: after duration_s, after `max_frames` frames,
// or when nothing arrived for idle_timeout_s after the first message (each
// 0 = never).
struct LoopEnd {
  double duration_s = 0, idle_timeout_s = 0;
  std::int64_t max_frames = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  bool Reached(std::int64_t frames, bool any,
               std::chrono::steady_clock::time_point last_message) const {
    const auto now = std::chrono::steady_clock::now();
    if (duration_s > 0 && std::chrono::duration<double>(now - start).count() >= duration_s)
      return true;
    if (max_frames > 0 && frames >= max_frames) return true;
    return idle_timeout_s > 0 && any &&
           std::chrono::duration<double>(now - last_message).count() >= idle_timeout_s;
  }
};

void RunSub(const SubArgs& a) {
  SkeletonSubscriber sub(StreamSubscription(a.endpoint, a.topic, a.server_key));
  std::optional<PoseFileWriter> jsonl;
  if (!a.jsonl.empty()) jsonl.emplace(a.jsonl);
  std::vector<MotionFrame> motion;
  std::optional<pb::StreamHeader> bvh_header;

  const LoopEnd end{a.duration_s, a.idle_timeout_s, a.frames};
  auto last_message = end.start, last_print = end.start;
  std::int64_t frames = 0, searching = 0, before_header = 0, gaps = 0, interval_frames = 0;
  std::int64_t last_frame = -1, dropped_reported = 0, last_written = -1, out_of_order = 0;
  std::int64_t mismatched = 0;
  std::vector<double> interval_latency;
  std::vector<double> all_latency;
  bool any = false;
  while (!g_interrupted.load() && !end.Reached(frames, any, last_message)) {
    auto m = sub.Receive(100);
    if (m && m->has_frame()) {
      any = true;
      last_message = std::chrono::steady_clock::now();
      const pb::SkeletonFrame& f = m->frame();
      if (!sub.header()) {
        ++before_header;  // cannot name the joints yet
        continue;
      }
      const pb::StreamHeader& h = *sub.header();
      ++frames;
      ++interval_frames;
      if (last_frame >= 0 && f.frame() > last_frame + 1) gaps += f.frame() - last_frame - 1;
      last_frame = f.frame();
      dropped_reported = f.dropped_framesets();
      interval_latency.push_back(f.latency_ms());
      all_latency.push_back(f.latency_ms());
      const bool tracking = f.canonical_size() > 0;
      searching += !tracking;
      // A frame that does not match its header (joint counts) is counted and
      // skipped: what was received so far is kept.
      try {
        if (jsonl && f.frame() > last_written) {  // pose files need increasing frames
          jsonl->Write(PoseFrameFromMessage(h, f));
          last_written = f.frame();
        } else if (jsonl) {
          ++out_of_order;
        }
        if (!a.bvh.empty() && tracking) {
          if (!bvh_header) bvh_header = h;
          motion.push_back(MotionFrameFromMessage(*bvh_header, f));
        }
      } catch (const std::invalid_argument& e) {
        if (mismatched++ == 0) fmt::print(stderr, "sub: {} (skipped; counted)\n", e.what());
      }
      const double since = std::chrono::duration<double>(last_message - last_print).count();
      if (!a.quiet && since >= 1.0) {
        std::sort(interval_latency.begin(), interval_latency.end());
        const double p50 =
            interval_latency.empty() ? 0 : interval_latency[interval_latency.size() / 2];
        std::string views;
        for (int v = 0; v < f.views_size(); ++v)
          views += fmt::format(" {}:{:.2f}", v < h.cameras_size() ? h.cameras(v) : "?",
                               f.views(v).w_s());
        fmt::print("{:6.1f} fps  latency p50 {:6.1f} ms  frame {:6d} {:<11}  {}  {}  {}  w_s{}\n",
                   interval_frames / since, p50, f.frame(), TrackingStateName(f.state()),
                   JointText(h, f, "neck"), JointText(h, f, "l_wrist"), JointText(h, f, "r_wrist"),
                   views);
        std::fflush(stdout);
        interval_latency.clear();
        interval_frames = 0;
        last_print = last_message;
      }
    }
  }
  std::sort(all_latency.begin(), all_latency.end());
  auto pct = [&](double q) {
    return all_latency.empty() ? 0.0
                               : all_latency[std::min(all_latency.size() - 1,
                                                      static_cast<size_t>(q * all_latency.size()))];
  };
  fmt::print(
      "sub: {} frames ({} searching), {} before the first header, {} frame numbers skipped, "
      "publisher reports {} framesets dropped; latency p50 {:.1f} ms p99 {:.1f} ms; {} "
      "malformed, {} not matching their header{}\n",
      frames, searching, before_header, gaps, dropped_reported, pct(0.5), pct(0.99),
      sub.malformed(), mismatched,
      out_of_order ? fmt::format(", {} not in frame order (not written to the JSONL)", out_of_order)
                   : "");
  if (!a.bvh.empty()) {
    if (!bvh_header || motion.empty())
      throw std::runtime_error(a.bvh + ": no tracked frame received, no BVH written");
    const double fps = bvh_header->nominal_fps() > 0 ? bvh_header->nominal_fps() : 30;
    WriteBvh(MotionToBvh(HierarchyFromHeader(*bvh_header), motion, 1.0 / fps), a.bvh);
    fmt::print("sub: {} frames -> {}\n", motion.size(), a.bvh);
  }
}

struct VmcArgs {
  std::string endpoint = "tcp://127.0.0.1:5555", topic, to = "127.0.0.1:39539", server_key;
  double rate_hz = 0, duration_s = 0, idle_timeout_s = 0;
  std::int64_t frames = 0;
};

// A bridge: any stagecap stream (stagecapd, a replay, a fusion node) as VMC
// to one receiver. The mapping is (re)built from every header whose
// skeleton differs from the last one; frames before a usable header, or
// of another protocol version, are counted and skipped.
void RunVmc(const VmcArgs& a) {
  VmcOptions vo;
  ParseVmcDestination(a.to, &vo);
  vo.rate_hz = a.rate_hz;
  VmcSender sender(vo);
  SkeletonSubscriber sub(StreamSubscription(a.endpoint, a.topic, a.server_key));
  fmt::print("vmc: {} -> VMC at {}{}\n", a.endpoint, sender.destination(),
             a.rate_hz > 0 ? fmt::format(" ({} Hz)", a.rate_hz) : std::string());
  std::fflush(stdout);
  std::optional<VmcMapping> mapping;
  std::string skeleton_key;  // the joints of the header the mapping was built from
  std::uint32_t refused_version = 0;
  const LoopEnd end{a.duration_s, a.idle_timeout_s, a.frames};
  auto last_message = end.start, last_warning = end.start - std::chrono::hours(1);
  std::int64_t frames = 0, sent = 0, searching = 0, unusable = 0, errors_warned = 0;
  bool any = false, waiting_said = false;
  while (!g_interrupted.load() && !end.Reached(frames, any, last_message)) {
    const auto m = sub.Receive(100);
    if (!m) continue;
    any = true;
    last_message = std::chrono::steady_clock::now();
    if (m->has_header()) {
      const pb::StreamHeader& h = m->header();
      if (h.protocol_version() != kStreamProtocolVersion) {
        if (refused_version != h.protocol_version())
          fmt::print(stderr,
                     "vmc: {} speaks stream protocol version {}; this stagecap reads version {}: "
                     "frames are skipped until a version-{} header arrives\n",
                     a.endpoint, h.protocol_version(), kStreamProtocolVersion,
                     kStreamProtocolVersion);
        refused_version = h.protocol_version();
        mapping.reset();
        skeleton_key.clear();
        continue;
      }
      refused_version = 0;
      std::string key;
      for (const pb::JointInfo& j : h.joints()) key += j.SerializeAsString();
      if (key == skeleton_key && mapping) continue;
      try {
        mapping.emplace(h);
        if (!skeleton_key.empty())
          fmt::print("vmc: the stream's skeleton changed (actor '{}'): mapping rebuilt\n",
                     h.actor());
        skeleton_key = key;
      } catch (const std::exception& e) {
        fmt::print(stderr, "vmc: {}\n", e.what());
        mapping.reset();
        skeleton_key = key;  // said once per skeleton
      }
      continue;
    }
    if (!m->has_frame()) continue;
    const pb::SkeletonFrame& f = m->frame();
    if (!mapping || f.protocol_version() != kStreamProtocolVersion) {
      ++unusable;
      if (!mapping && !waiting_said && refused_version == 0) {
        fmt::print("vmc: waiting for the stream header (publishers send it every second)\n");
        std::fflush(stdout);
        waiting_said = true;
      }
      continue;
    }
    ++frames;
    searching += f.joints_size() == 0;
    if (!sender.Due(MonotonicNowNs())) continue;
    VmcFrame vf;
    try {
      vf = mapping->Map(f);
    } catch (const std::exception& e) {
      ++unusable;
      fmt::print(stderr, "vmc: {}\n", e.what());
      continue;
    }
    if (sender.Send(vf)) {
      ++sent;
    } else if (std::chrono::steady_clock::now() - last_warning > std::chrono::seconds(5)) {
      fmt::print(stderr, "vmc: {} ({} failed sends, {} since the last warning)\n",
                 sender.last_error(), sender.errors(), sender.errors() - errors_warned);
      errors_warned = sender.errors();
      last_warning = std::chrono::steady_clock::now();
    }
  }
  fmt::print(
      "vmc: {} frames received ({} searching), {} sent to {}, {} failed sends, {} frames "
      "without a usable header, {} malformed messages\n",
      frames, searching, sent, sender.destination(), sender.errors(), unusable, sub.malformed());
}

struct ExportArgs {
  std::string poses, out, actor, skeleton;
  double fps = 30;
};

void RunExportBvh(const ExportArgs& a) {
  const std::vector<PoseFrame> poses = ReadPoseFile(a.poses);
  if (poses.empty()) throw std::runtime_error(a.poses + ": no frames");
  Skeleton skeleton = Skeleton::Default();
  if (!a.actor.empty()) {
    skeleton = LoadActor(a.actor).skeleton;
  } else if (!a.skeleton.empty()) {
    std::ifstream in(a.skeleton);
    if (!in) throw std::runtime_error(a.skeleton + ": cannot read");
    std::stringstream ss;
    ss << in.rdbuf();
    skeleton = Skeleton::FromYaml(ss.str(), a.skeleton);
  } else {
    // No skeleton given: the default one with bone lengths measured from the poses.
    std::vector<CanonicalTargets> targets;
    for (const PoseFrame& p : poses) targets.push_back(TargetsFromPoseFrame(p));
    skeleton = FitBoneLengthsToTargets(Skeleton::Default(), targets);
  }
  std::int64_t last = 0;
  for (const PoseFrame& p : poses) last = std::max(last, p.frame);
  double rms = 0;
  const std::vector<Eigen::VectorXd> dofs =
      FitSkeletonToPoseSequence(skeleton, poses, last + 1, {}, &rms);
  std::vector<MotionFrame> frames;
  for (const Eigen::VectorXd& d : dofs) frames.push_back(MotionFrameFromDofs(skeleton, d));
  WriteBvh(MotionToBvh(HierarchyFromSkeleton(skeleton), frames, 1.0 / a.fps), a.out);
  fmt::print("export-bvh: {} frames, {} joints, skeleton fit median RMS {:.1f} mm -> {}\n",
             frames.size(), skeleton.num_joints(), rms * 1000, a.out);
}

}  // namespace

void RegisterStreamCommands(CLI::App& app) {
  auto sub_args = std::make_shared<SubArgs>();
  CLI::App* sub = app.add_subcommand("sub", "Subscribe to a stagecapd skeleton stream");
  sub->add_option("--endpoint", sub_args->endpoint, "Publisher endpoint")->capture_default_str();
  sub->add_option("--topic", sub_args->topic, "Actor to follow (default: all)");
  sub->add_option("--jsonl", sub_args->jsonl, "Record the canonical joints (SPEC.md pose file)");
  sub->add_option("--bvh", sub_args->bvh, "Record the skeleton motion as BVH (written at the end)");
  sub->add_option("--frames", sub_args->frames, "Stop after this many frames");
  sub->add_option("--duration", sub_args->duration_s, "Stop after this many seconds");
  sub->add_option("--idle-timeout", sub_args->idle_timeout_s,
                  "Stop when no frame arrived for this many seconds (after the first)");
  sub->add_option("--server-key", sub_args->server_key, "The publisher's CURVE public key (Z85)");
  sub->add_flag("--quiet", sub_args->quiet, "No live summary");
  sub->callback([sub_args] { RunSub(*sub_args); });

  auto va = std::make_shared<VmcArgs>();
  CLI::App* v = app.add_subcommand(
      "vmc", "Send a stagecap stream to an animation tool as VMC (OSC over UDP)");
  v->add_option("--endpoint", va->endpoint, "Publisher endpoint")->capture_default_str();
  v->add_option("--to", va->to, "The VMC receiver, HOST:PORT (VSeeFace, Warudo, VMC4U ...)")
      ->capture_default_str();
  v->add_option("--rate", va->rate_hz, "Most frames per second sent (0 = every frame)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  v->add_option("--topic", va->topic, "Actor to follow (default: all)");
  v->add_option("--frames", va->frames, "Stop after this many frames");
  v->add_option("--duration", va->duration_s, "Stop after this many seconds");
  v->add_option("--idle-timeout", va->idle_timeout_s,
                "Stop when nothing arrived for this many seconds (after the first message)");
  v->add_option("--server-key", va->server_key, "The publisher's CURVE public key (Z85)");
  v->callback([va] { RunVmc(*va); });
  auto ex = std::make_shared<ExportArgs>();
  CLI::App* e = app.add_subcommand("export-bvh", "Convert a pose file (JSONL) to BVH");
  e->add_option("--poses", ex->poses, "Pose file (tracker output or ground truth)")->required();
  e->add_option("--out", ex->out, "BVH file to write")->required();
  e->add_option("--actor", ex->actor, "Actor whose skeleton to use (actor.yaml)");
  e->add_option("--skeleton", ex->skeleton, "Skeleton YAML to use");
  e->add_option("--fps", ex->fps, "Frame rate of the pose file")->capture_default_str();
  e->callback([ex] { RunExportBvh(*ex); });

  auto ctl_endpoint = std::make_shared<std::string>("tcp://127.0.0.1:5556");
  auto ctl_command = std::make_shared<std::string>();
  auto ctl_dir = std::make_shared<std::string>();
  auto ctl_timeout_ms = std::make_shared<int>(2000);
  CLI::App* c = app.add_subcommand("ctl", "Send a command to stagecapd's control socket");
  c->add_option("--endpoint", *ctl_endpoint, "Control endpoint")->capture_default_str();
  c->add_option("command", *ctl_command,
                "status | start_recording | stop_recording | reset | shutdown")
      ->required();
  c->add_option("--dir", *ctl_dir, "Session directory (start_recording)");
  c->add_option("--timeout-ms", *ctl_timeout_ms, "How long to wait for the reply")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->callback([=] {
    nlohmann::json req = {{"command", *ctl_command}};
    if (!ctl_dir->empty()) req["dir"] = *ctl_dir;
    const nlohmann::json reply = ControlRequest(*ctl_endpoint, req, *ctl_timeout_ms);
    fmt::print("{}\n", reply.dump(2));
    if (!reply.value("ok", false)) SetExitCode(1);
  });

  CLI::App* k = app.add_subcommand("keygen", "Print a CURVE key pair for publish.curve_secret_key");
  k->callback([] {
    const CurveKeyPair kp = GenerateCurveKeyPair();
    fmt::print(
        "curve_public_key: \"{}\"   # give to subscribers (stagecap sub --server-key)\n"
        "curve_secret_key: \"{}\"   # publish.curve_secret_key in the daemon config\n",
        kp.public_key, kp.secret_key);
  });
}

}  // namespace stagecap::cli
