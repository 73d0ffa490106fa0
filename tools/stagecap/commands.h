#pragma once
// Subcommands of the `stagecap` tool. Each Register* adds one CLI11
// subcommand whose callback does the work; a command reports failure by
// throwing (std::exception) or by calling SetExitCode. Exit codes:
//   0  success
//   1  the job failed: bad input (file, field, device named on stderr) or a
//      failed check
//   2  usage error (unknown flag, missing argument)

#include <CLI/CLI.hpp>

namespace stagecap::cli {

void RegisterVersionCommand(CLI::App& app);
void PrintVersion();
void RegisterCalibCheckCommand(CLI::App& app);
void RegisterCalibrateCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterRenderCommand(CLI::App& app);
void RegisterActorCommand(CLI::App& app);
void RegisterSimulateCommand(CLI::App& app);
void RegisterSegmentCommands(CLI::App& app);
void RegisterImportCommand(CLI::App& app);
void RegisterFitSkeletonCommand(CLI::App& app);
void RegisterTrackCommands(CLI::App& app);
void RegisterDetectCommand(CLI::App& app);
void RegisterCamerasCommand(CLI::App& app);
void RegisterRecordCommand(CLI::App& app);
void RegisterStreamCommands(CLI::App& app);  // sub, export-bvh, ctl, keygen

// Sets the process exit code for a command that completed but failed a check.
void SetExitCode(int code);
int ExitCode();

}  // namespace stagecap::cli
