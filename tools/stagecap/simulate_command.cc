// stagecap simulate --scenario FILE|NAME --out DIR [--frames N] [--seed S] [--preview] [--codec
// ffv1|mjpg]
#include <chrono>
#include <cstdio>

#include <fmt/format.h>

#include "sim/simulator.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

struct SimulateArgs {
  std::string scenario;
  std::string out;
  int frames = 0;
  std::int64_t seed = -1;
  bool preview = false;
  std::string codec = "huffyuv";
};

void Run(const SimulateArgs& args) {
  const Scenario scenario = LoadScenario(args.scenario);
  Simulator sim(scenario);
  SimulationOptions o;
  o.frames = args.frames;
  o.seed = args.seed;
  o.preview = args.preview;
  o.codec = ParseVideoCodec(args.codec);
  const auto start = std::chrono::steady_clock::now();
  double last_print = -1;
  const SimulationStats stats = sim.Run(args.out, o, [&](int done, int total) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (done < total && s - last_print < 0.25) return;  // at most 4 updates a second
    last_print = s;
    const int width = 30, filled = width * done / total;
    std::fprintf(stderr, "\r[%s%s] %d/%d frames  %.1f fps", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total, done / std::max(s, 1e-9));
    if (done == total) std::fprintf(stderr, "\n");
  });
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& c : stats.shirt_rgb) {
    if (c.x() < 0) continue;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  fmt::print("wrote {}: {} frames x {} cameras in {:.1f} s ({:.1f} fps)\n", args.out, stats.frames,
             sim.cameras().size(), stats.seconds, stats.frames / stats.seconds);
  fmt::print(
      "shirt mean sRGB over the session: R {:.0f}..{:.0f}  G {:.0f}..{:.0f}  B {:.0f}..{:.0f} "
      "(stats/shirt_rgb.csv)\n",
      lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
  if (!stats.preview.empty()) fmt::print("contact sheet: {}\n", stats.preview.string());
}

}  // namespace

void RegisterSimulateCommand(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  std::string names;
  for (const auto& n : BuiltinScenarioNames()) names += (names.empty() ? "" : ", ") + n;
  CLI::App* cmd =
      app.add_subcommand("simulate", "Render a simulated multi-view session with ground truth");
  cmd->add_option("--scenario", args->scenario, "scenario YAML, or a built-in name (" + names + ")")
      ->required();
  cmd->add_option("--out", args->out, "session directory to write")->required();
  cmd->add_option("--frames", args->frames, "number of frames (default: the scenario's)");
  cmd->add_option("--seed", args->seed, "random seed (default: the scenario's)");
  cmd->add_flag("--preview", args->preview,
                "also write preview.png: one frame per camera at three lighting moments");
  cmd->add_option("--codec", args->codec,
                  "huffyuv (lossless, fast) | ffv1 (lossless, smaller, slower) | mjpg (lossy)")
      ->capture_default_str();
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
