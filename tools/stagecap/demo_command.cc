// stagecap demo: the README's first command. It runs on a fresh install with
// no cameras and no outside data. For now: the version and the camera-model
// self-check on a generated camera ring.
#include <fmt/format.h>

#include "core/camera_self_check.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

void RunDemo() {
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
  if (!r.passed) SetExitCode(1);
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("demo", "Run the bundled demo (no cameras needed)");
  cmd->callback(RunDemo);
}

}  // namespace stagecap::cli
