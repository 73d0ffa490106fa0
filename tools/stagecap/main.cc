// stagecap: the command-line tool (subcommands like git or colmap).
#include <exception>
#include <iostream>

#include "core/malloc_tuning.h"
#include "core/logging.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {
int exit_code = 0;
}
void SetExitCode(int code) { exit_code = code; }
int ExitCode() { return exit_code; }
}  // namespace stagecap::cli

int main(int argc, char** argv) {
  stagecap::TuneMallocForFrames(/*frame_buffers=*/false);  // as stagecapd (record and sub run for hours)
  CLI::App app{"stagecap: markerless multi-camera motion capture"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|critical|off")
      ->capture_default_str();
  app.parse_complete_callback([&] { stagecap::SetLogLevel(stagecap::ParseLogLevel(log_level)); });

  stagecap::cli::RegisterVersionCommand(app);
  stagecap::cli::RegisterCalibCheckCommand(app);
  stagecap::cli::RegisterCalibrateCommands(app);
  stagecap::cli::RegisterDemoCommand(app);
  stagecap::cli::RegisterRenderCommand(app);
  stagecap::cli::RegisterActorCommand(app);
  stagecap::cli::RegisterSimulateCommand(app);
  stagecap::cli::RegisterSegmentCommands(app);
  stagecap::cli::RegisterImportCommand(app);
  stagecap::cli::RegisterFitSkeletonCommand(app);
  stagecap::cli::RegisterTrackCommands(app);
  stagecap::cli::RegisterDetectCommand(app);
  stagecap::cli::RegisterCamerasCommand(app);
  stagecap::cli::RegisterRecordCommand(app);
  stagecap::cli::RegisterStreamCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "stagecap: error: " << e.what() << "\n";
    return 1;
  }
  return stagecap::cli::ExitCode();
}
