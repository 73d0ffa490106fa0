#include <Eigen/Core>
#include <fmt/format.h>
#include <opencv2/core/version.hpp>
#include <spdlog/version.h>

#include "core/version.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {

void PrintVersion() {
  fmt::print("stagecap {} (package {}, {}, {})\n", kVersion, kPackageVersion, kGitRevision,
             kBuildType);
  fmt::print("  OpenCV {}, Eigen {}.{}.{}, spdlog {}.{}.{}\n", CV_VERSION, EIGEN_WORLD_VERSION,
             EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, SPDLOG_VER_MAJOR, SPDLOG_VER_MINOR,
             SPDLOG_VER_PATCH);
}

void RegisterVersionCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("version", "Print the version and the library versions");
  cmd->callback(PrintVersion);
}

}  // namespace stagecap::cli
