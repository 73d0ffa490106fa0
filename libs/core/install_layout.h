#pragma once
// Where an installed stagecap finds its files (`cmake --install`, the Debian
// package), found from the running executable so that a prefix works
// wherever it is (a temporary prefix, an extracted package):
//   <prefix>/bin/stagecap[d]          the executables
//   <prefix>/share/stagecap/          config/, proto/, python/, models/
//   <sysconf>/stagecap/               the daemon's config (stagecapd.yaml)
// with <sysconf> = /etc for the prefix /usr (the package) and <prefix>/etc
// for any other (cmake/install_generated.cmake installs it so; an extracted
// package's <root>/usr looks in <root>/usr/etc, i.e. only its
// share/stagecap/config). The build tree has no such layout: lookups fall
// back to the build tree's own paths there, and environment variables
// (STAGECAP_MODEL_DIR, STAGECAP_CONFIG_DIR) come before both.

#include <filesystem>
#include <optional>
#include <vector>

namespace stagecap {

struct InstallLayout {
  std::filesystem::path prefix;      // <prefix>
  std::filesystem::path data_dir;    // <prefix>/share/stagecap
  std::filesystem::path config_dir;  // <sysconf>/stagecap
};

// The layout an executable at `executable` (absolute) would be installed in:
// <prefix> is its folder's parent. Pure path arithmetic (nothing is read).
InstallLayout LayoutForExecutable(const std::filesystem::path& executable);

// The running executable (/proc/self/exe); empty if it cannot be read.
std::filesystem::path RunningExecutable();

// The running executable's layout if it is installed (its data_dir exists),
// else nullopt (a build tree).
std::optional<InstallLayout> InstalledLayout();

// Resolves a config file argument: an existing path is returned as given; a
// relative one that does not exist is looked up, in order, in
// $STAGECAP_CONFIG_DIR, the installed config_dir and data_dir/config (so
// `stagecapd --config replay-demo.yaml` finds the shipped example). Returns
// `name` unchanged when nothing matches (the caller's error then names it);
// *searched (optional) gets the folders tried.
std::filesystem::path FindConfigFile(const std::filesystem::path& name,
                                     std::vector<std::filesystem::path>* searched = nullptr);

// FindConfigFile for a file that must exist: throws std::runtime_error
// "<name>: no such config file (also looked in <folders>)" otherwise.
std::filesystem::path RequireConfigFile(const std::filesystem::path& name);

}  // namespace stagecap
