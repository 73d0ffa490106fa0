// stagecap cameras [--fake] [--config FILE [--node NAME]]
//
// Lists the connected cameras (Aravis GigE/USB3 Vision, V4L2). With --config,
// also opens and configures every camera of the studio config and reports,
// per camera, whether it is usable (exit 1 when one is not). A config with
// capture nodes (nodes:, docs/service.md "Scale-out") lists every node and
// its cameras; --node checks only that node's (run it on the node's machine).
#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "acquisition/aravis_camera.h"
#include "acquisition/studio_config.h"
#include "acquisition/v4l2_camera.h"
#include "core/install_layout.h"
#include "pipeline/service_config.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

struct CamerasArgs {
  bool fake = false;
  std::string config, node;
};

void Run(const CamerasArgs& args) {
  std::vector<CameraInfo> all = ListAravisCameras(args.fake);
  for (auto& c : ListV4l2Cameras()) all.push_back(c);
  fmt::print("{:<8} {:<28} {:<14} {:<12} {:<20} {}\n", "backend", "id", "serial", "protocol",
             "vendor", "model");
  for (const CameraInfo& c : all)
    fmt::print("{:<8} {:<28} {:<14} {:<12} {:<20} {}\n", c.backend, c.id, c.serial, c.protocol,
               c.vendor, c.model);
  if (all.empty())
    fmt::print("(no cameras found{})\n", args.fake ? "" : "; --fake adds Aravis' Fake camera");
  if (args.config.empty()) return;

  // A daemon config is a studio config with the service's sections.
  const ServiceConfig service = LoadServiceConfig(RequireConfigFile(args.config));
  const StudioConfig& config = service.studio;
  fmt::print("\nstudio '{}' ({}):\n", config.name, args.config);
  if (service.nodes) {
    fmt::print("  fusion node: {} (segmentation timeout {:.0f} ms, node timeout {:.1f} s)\n",
               service.nodes->endpoint, service.nodes->segment_timeout_ms,
               service.nodes->node_timeout_s);
    for (const CaptureNodeConfig& n : service.nodes->capture)
      fmt::print("  capture node {:<12} {}\n", n.name, fmt::join(n.cameras, ", "));
  }
  const CaptureNodeConfig* only = nullptr;
  if (!args.node.empty()) {
    only = service.nodes ? service.nodes->Find(args.node) : nullptr;
    if (!only)
      throw std::runtime_error(
          fmt::format("--node: no capture node '{}' in {}", args.node, args.config));
    fmt::print("checking the cameras of capture node '{}':\n", args.node);
  }
  int failed = 0;
  for (const CameraConfig& c : config.cameras) {
    if (only &&
        std::find(only->cameras.begin(), only->cameras.end(), c.name) == only->cameras.end())
      continue;
    auto dev = MakeCameraDevice(c);
    try {
      dev->Open();
      dev->Configure(c.stream);
      fmt::print("  {:<10} ok      {} {} {}x{} {} {:.1f} fps\n", c.name, c.backend, dev->info().id,
                 c.stream.width, c.stream.height, PixelFormatName(c.stream.pixel_format),
                 c.stream.fps);
    } catch (const std::exception& e) {
      ++failed;
      fmt::print("  {:<10} FAILED  {}\n", c.name, e.what());
    }
    dev->Close();
  }
  if (failed > 0) SetExitCode(1);
}

}  // namespace

void RegisterCamerasCommand(CLI::App& app) {
  auto args = std::make_shared<CamerasArgs>();
  CLI::App* cmd = app.add_subcommand("cameras", "List connected cameras (Aravis, V4L2)");
  cmd->add_flag("--fake", args->fake, "Include Aravis' in-process Fake camera (Fake_1)");
  // Not CLI::ExistingFile: a bare name is looked up (core/install_layout.h).
  cmd->add_option("--config", args->config,
                  "Also check every camera of this studio config (a path, or a name looked up "
                  "in $STAGECAP_CONFIG_DIR, /etc/stagecap and the installed examples)");
  cmd->add_option("--node", args->node,
                  "With --config: check only this capture node's cameras (nodes.capture)");
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
