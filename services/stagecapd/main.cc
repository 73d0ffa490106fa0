// stagecapd --config FILE [--replay DIR] [--pacing recorded|consumer]
//           [--method bt|bt_det|full] [--publish ENDPOINT] [--control ENDPOINT]
//           [--role single|capture|fusion] [--node NAME] [--log-level info]
//
// The capture daemon: cameras (or a replayed session) -> synchronizer ->
// oneTBB flow graph (detection per view, tracker) -> ZeroMQ skeleton stream
// (proto/stagecap.proto). libs/pipeline/capture_service.h has the shape,
// libs/pipeline/service_config.h the config, libs/pipeline/control.h the
// control commands. With several machines (docs/service.md "Scale-out"),
// one studio file lists the nodes; each process is started with its role:
// `--role capture --node NAME` on the machines with cameras, `--role fusion`
// on the one that tracks and publishes.
//
// Signals: SIGINT / SIGTERM finish the framesets in flight, flush a running
// recording and exit 0. A second signal exits at once (code 130).
//
// Exit codes:
//   0  clean shutdown (signal, "shutdown" command, end of a replay)
//   1  configuration or start-up error (the message names the file, key,
//      camera or endpoint)
//   2  usage error
//   3  runtime failure (no camera of a replay ever delivered)
#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "core/install_layout.h"
#include "core/logging.h"
#include "core/malloc_tuning.h"
#include "core/version.h"
#include "pipeline/capture_node.h"
#include "pipeline/capture_service.h"

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signals{0};

void OnSignal(int) {
  if (g_signals.fetch_add(1) >= 1) std::_Exit(130);
  g_stop.store(true);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string malloc_tuning = stagecap::TuneMallocForFrames(/*frame_buffers=*/false);  // before any thread
  CLI::App app{"stagecapd: real-time markerless motion capture daemon"};
  std::string config_path, replay, pacing, method, publish, control, monitor, role, node,
      log_level = "info";
  bool version = false;
  app.add_option("--config", config_path,
                 "Daemon config (YAML; see config/replay-demo.yaml); a bare name is looked up "
                 "in $STAGECAP_CONFIG_DIR, /etc/stagecap and the installed examples");
  app.add_option("--replay", replay, "Replay this session instead of the config's cameras");
  app.add_option("--pacing", pacing,
                 "Replay pacing: recorded (real time) | consumer (as fast as "
                 "the pipeline takes them, nothing dropped)");
  app.add_option("--method", method, "bt | bt_det | full (overrides pipeline.method)");
  app.add_option("--publish", publish, "Skeleton stream endpoint (overrides publish.endpoint)");
  app.add_option("--control", control, "Control endpoint (overrides control.endpoint; '' = off)");
  app.add_option("--monitor", monitor,
                 "Web monitor HOST:PORT (overrides monitor.listen; '' = off); off loopback it "
                 "needs monitor.token in the config");
  app.add_option("--role", role,
                 "single | capture | fusion (overrides role:; capture and fusion need the "
                 "config's nodes section)");
  app.add_option("--node", node, "A capture node's name in nodes.capture (overrides node:)");
  app.add_option("--log-level", log_level, "trace | debug | info | warn | error");
  app.add_flag("--version", version, "Print the version");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (version) {
    std::cout << "stagecapd " << stagecap::kVersion << " (package " << stagecap::kPackageVersion
              << ", " << stagecap::kGitRevision << ")\n";
    return 0;
  }
  if (config_path.empty() && replay.empty()) {
    std::cerr << "stagecapd: give --config FILE or --replay SESSION\n";
    return 2;
  }
  // Every subsystem's logger (core/logging.h's registry, not spdlog's).
  try {
    stagecap::SetLogLevel(stagecap::ParseLogLevel(log_level));
  } catch (const std::invalid_argument& e) {
    std::cerr << "stagecapd: --log-level: " << e.what() << "\n";
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  auto log = stagecap::GetLogger("stagecapd");
  if (!malloc_tuning.empty()) log->debug("malloc: {}", malloc_tuning);
  try {
    stagecap::ServiceConfig config;
    std::optional<std::filesystem::path> replay_session;
    if (!replay.empty()) replay_session = replay;
    if (!config_path.empty()) {
      // A bare name is looked up where an installed stagecap keeps its
      // configs (/etc/stagecap, <prefix>/share/stagecap/config).
      config =
          stagecap::LoadServiceConfig(stagecap::RequireConfigFile(config_path), replay_session);
    }
    if ((!replay.empty() && config_path.empty()) || !pacing.empty()) {
      stagecap::ReplayOptions ro;
      if (!config.studio.cameras.empty() && config.studio.cameras[0].backend == "replay")
        ro = config.studio.cameras[0].replay;
      if (pacing == "consumer")
        ro.pacing = stagecap::ReplayPacing::kConsumer;
      else if (pacing == "recorded")
        ro.pacing = stagecap::ReplayPacing::kRecorded;
      else if (!pacing.empty())
        throw std::runtime_error("--pacing: expected recorded or consumer, got '" + pacing + "'");
      if (replay.empty() && !config.replay_session)
        throw std::runtime_error("--pacing: the config replays no session (give --replay)");
      const std::filesystem::path session =
          !replay.empty() ? std::filesystem::path(replay) : *config.replay_session;
      stagecap::UseReplaySession(config, session, ro);
    }
    if (!method.empty()) config.pipeline.tracker.method = stagecap::ParseTrackingMethod(method);
    if (!publish.empty()) config.publish.endpoint = publish;
    if (app.count("--control")) config.control.endpoint = control;
    if (app.count("--monitor") && monitor.empty()) {
      config.monitor.reset();
    } else if (app.count("--monitor")) {
      if (!config.monitor) config.monitor = stagecap::MonitorOptions{};
      config.monitor->listen = monitor;
    }
    stagecap::SetNodeRole(config, role, node,
                          config_path.empty() ? std::string("--role") : config_path);
    int code = 0;
    if (config.role == stagecap::NodeRole::kCapture) {
      stagecap::CaptureNode capture(std::move(config));
      code = capture.Run(g_stop);
    } else {
      stagecap::CaptureService service(std::move(config));
      code = service.Run(g_stop);
    }
    log->info("exit {}", code);
    return code;
  } catch (const std::exception& e) {
    log->error("{}", e.what());
    std::cerr << "stagecapd: " << e.what() << "\n";
    return 1;
  }
}
