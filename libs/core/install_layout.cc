#include "core/install_layout.h"

#include <cstdlib>
#include <stdexcept>
#include <string>
#include <system_error>

namespace stagecap {

namespace fs = std::filesystem;

InstallLayout LayoutForExecutable(const fs::path& executable) {
  InstallLayout layout;
  layout.prefix = executable.lexically_normal().parent_path().parent_path();
  layout.data_dir = layout.prefix / "share" / "stagecap";
  // As cmake/install_generated.cmake installs: /etc for the prefix /usr,
  // <prefix>/etc for any other.
  const fs::path sysconf = layout.prefix == "/usr" ? fs::path("/etc") : layout.prefix / "etc";
  layout.config_dir = sysconf / "stagecap";
  return layout;
}

fs::path RunningExecutable() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

std::optional<InstallLayout> InstalledLayout() {
  const fs::path exe = RunningExecutable();
  if (exe.empty()) return std::nullopt;
  InstallLayout layout = LayoutForExecutable(exe);
  std::error_code ec;
  if (!fs::is_directory(layout.data_dir, ec)) return std::nullopt;
  return layout;
}

fs::path FindConfigFile(const fs::path& name, std::vector<fs::path>* searched) {
  std::error_code ec;
  if (name.empty() || fs::exists(name, ec) || name.is_absolute()) return name;
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("STAGECAP_CONFIG_DIR"); env && *env) dirs.emplace_back(env);
  if (const auto layout = InstalledLayout()) {
    dirs.push_back(layout->config_dir);
    dirs.push_back(layout->data_dir / "config");
  }
  if (searched) *searched = dirs;
  for (const fs::path& dir : dirs) {
    const fs::path candidate = dir / name;
    if (fs::is_regular_file(candidate, ec)) return candidate;
  }
  return name;
}

fs::path RequireConfigFile(const fs::path& name) {
  std::vector<fs::path> searched;
  const fs::path found = FindConfigFile(name, &searched);
  std::error_code ec;
  if (fs::exists(found, ec)) return found;
  std::string where;
  for (const fs::path& d : searched) where += (where.empty() ? "" : ", ") + d.string();
  throw std::runtime_error(name.string() + ": no such config file" +
                           (where.empty() ? std::string() : " (also looked in " + where + ")"));
}

}  // namespace stagecap
