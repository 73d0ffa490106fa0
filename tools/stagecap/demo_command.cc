// stagecap demo: the README's first command. It runs on a fresh install with
// no cameras and no outside data: the version, the camera-model self-check on
// a generated camera ring, and a short simulated session (stage_lights, the
// generated actor, CMU clip 01_01 from Debian's assimp-testmodels) with its
// contact sheet. Later stages add tracking and the streamed skeleton.
#include <filesystem>

#include <fmt/format.h>

#include "core/camera_self_check.h"
#include "sim/simulator.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

struct DemoArgs {
  std::string out = "stagecap_demo";
  // 10 s at 30 fps: a stream long enough for its latency percentiles to mean
  // something (over 2 s the p99 was the track's start frame).
  int frames = 300;
};

void RunDemo(const DemoArgs& args) {
  PrintVersion();
  CameraSelfCheckOptions options;
  const CameraSelfCheckReport r = RunCameraSelfCheck(options);
  fmt::print(
      "\ncamera model self-check: {} cameras ({}x{}, hfov {} deg, k1 {}), {} random points "
      "in a {:.1f} m cube\n",
      r.cameras.size(), options.ring.width, options.ring.height, options.ring.horizontal_fov_deg,
      options.ring.distortion[0], options.num_points, 2 * options.volume_half_extent_m);
  fmt::print("{:<8} {:>8} {:>16} {:>18}\n", "camera", "visible", "ray_error_m", "jacobian_rel_err");
  for (const auto& c : r.cameras) {
    fmt::print("{:<8} {:>7.1f}% {:>16.3e} {:>18.3e}\n", c.name, 100 * c.visible_fraction,
               c.max_ray_error_m, c.max_jacobian_rel_error);
  }
  fmt::print("triangulation (DLT, all views): max error {:.3e} m\n", r.max_triangulation_error_m);
  fmt::print("calibration.toml round trip: {}\n",
             r.toml_round_trip_ok ? "ok (bit-exact intrinsics, rotation to 1e-14)" : "MISMATCH");
  fmt::print("self-check: {}\n", r.passed ? "PASSED" : "FAILED");
  if (!r.passed) {
    SetExitCode(1);
    return;
  }
  // A short simulated session.
  Scenario scenario = LoadScenario("stage_lights");
  if (!std::filesystem::exists(scenario.motion.bvh)) {
    fmt::print(
        "\nsimulation skipped: {} is missing (scripts/setup.sh installs assimp-testmodels)\n",
        scenario.motion.bvh);
    return;
  }
  Simulator sim(scenario);
  SimulationOptions o;
  o.frames = args.frames;
  o.preview = true;
  const std::filesystem::path out = std::filesystem::path(args.out) / "stage_lights";
  const SimulationStats stats = sim.Run(out, o);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& c : stats.shirt_rgb) {
    if (c.x() < 0) continue;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  fmt::print("\nsimulated session: {} ({} frames x {} cameras {}x{}, {:.1f} fps)\n", out.string(),
             stats.frames, sim.cameras().size(), sim.cameras()[0].width, sim.cameras()[0].height,
             stats.frames / stats.seconds);
  fmt::print(
      "  under the changing light the shirt's mean sRGB ranges R {:.0f}..{:.0f}, G {:.0f}..{:.0f}, "
      "B {:.0f}..{:.0f}\n",
      lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
  fmt::print("  contact sheet: {}\n", stats.preview.string());
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand("demo", "Run the bundled demo (no cameras needed)");
  cmd->add_option("--out", args->out, "folder for the demo's session")->capture_default_str();
  cmd->add_option("--frames", args->frames, "frames to simulate")->capture_default_str();
  cmd->callback([args] { RunDemo(*args); });
}

}  // namespace stagecap::cli
