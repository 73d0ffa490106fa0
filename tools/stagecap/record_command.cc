// stagecap record --config FILE --out DIR --duration S [--codec C] [--name N]
//
// Records the studio's cameras into a session (docs/session_format.md) with
// one writer thread per camera. Cameras that fail to start are reported by
// name and recorded as missing while the others record; SIGINT/SIGTERM stop
// the recording cleanly; a kill -9 leaves a session that opens up to the last
// checkpoint. Prints per-camera counts (written, missing, dropped) and the
// peak memory.
#include <csignal>

#include <fmt/format.h>

#include "acquisition/recorder.h"
#include "acquisition/studio_config.h"
#include "core/install_layout.h"
#include "core/logging.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

struct RecordArgs {
  std::string config, out, codec, name;
  double duration_s = 10;
};

void Run(const RecordArgs& args) {
  const StudioConfig config = LoadStudioConfig(RequireConfigFile(args.config));
  const std::vector<Camera> cameras = StudioCameras(config);
  SessionInfo info;
  info.name = args.name.empty() ? config.name : args.name;
  info.fps = config.group.sync.fps;
  info.codec = args.codec.empty() ? config.recording.codec : ParseVideoCodec(args.codec);
  info.actor = "live";
  info.provenance["generator"] = "stagecap record";
  info.provenance["config"] = args.config;
  info.provenance["created_unix_s"] = std::to_string(std::time(nullptr));

  CameraGroup group(MakeGroupCameras(config), config.group);
  const auto errors = group.Start();
  for (const auto& e : errors) fmt::print(stderr, "stagecap record: camera failed: {}\n", e);
  if (static_cast<int>(errors.size()) == group.num_cameras())
    throw std::runtime_error("no camera started");

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  RecorderOptions ro;
  ro.num_frames = static_cast<std::int64_t>(std::llround(args.duration_s * info.fps));
  ro.writer_queue = config.recording.writer_queue;
  ro.checkpoint_s = config.recording.checkpoint_s;
  const RecordingStats st = RecordSession(group, args.out, info, cameras, ro, &g_stop);
  group.Stop();

  fmt::print("recorded {} framesets ({} complete) in {:.1f} s to {}\n", st.framesets, st.complete,
             st.elapsed_s, args.out);
  fmt::print("{:<10} {:>8} {:>8} {:>14} {:>14} {:>10}\n", "camera", "written", "missing",
             "writer_dropped", "camera_dropped", "sync_late");
  std::int64_t dropped = 0;
  for (int c = 0; c < group.num_cameras(); ++c) {
    fmt::print("{:<10} {:>8} {:>8} {:>14} {:>14} {:>10}\n", cameras[c].name, st.written[c],
               st.missing[c], st.writer_dropped[c], st.camera_dropped[c], st.sync_late[c]);
    dropped += st.writer_dropped[c] + st.camera_dropped[c] + st.missing[c] + st.sync_late[c];
  }
  fmt::print(
      "sync queue dropped {} framesets ({} more before the first full frameset); max writer "
      "queue {}; peak RSS {:.1f} MiB\n",
      st.sync_dropped, st.dropped_before_start, st.max_writer_queue, st.peak_rss_kb / 1024.0);
  fmt::print("total dropped/missing frames: {}\n", dropped + st.sync_dropped);
  if (st.idle_timeout) SetExitCode(1);
}

}  // namespace

void RegisterRecordCommand(CLI::App& app) {
  auto args = std::make_shared<RecordArgs>();
  CLI::App* cmd = app.add_subcommand("record", "Record a session from the studio's cameras");
  // Not CLI::ExistingFile: a bare name is looked up (core/install_layout.h).
  cmd->add_option("--config", args->config,
                  "Studio config (YAML; a path, or a name looked up in $STAGECAP_CONFIG_DIR, "
                  "/etc/stagecap and the installed examples)")
      ->required();
  cmd->add_option("--out", args->out, "Session directory to create")->required();
  cmd->add_option("--duration", args->duration_s, "Seconds to record")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--codec", args->codec, "huffyuv | ffv1 | mjpg (default: the config's)");
  cmd->add_option("--name", args->name, "Session name (default: the studio's)");
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
