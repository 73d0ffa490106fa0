#include "core/install_layout.h"

#include <cstdlib>
#include <fstream>

#include <catch2/catch.hpp>

#include "support/shared_data.h"

namespace stagecap {
namespace {

namespace fs = std::filesystem;

TEST_CASE("install layout: the package, a temporary prefix, an extracted package") {
  const InstallLayout deb = LayoutForExecutable("/usr/bin/stagecapd");
  CHECK(deb.prefix == "/usr");
  CHECK(deb.data_dir == "/usr/share/stagecap");
  CHECK(deb.config_dir == "/etc/stagecap");
  const InstallLayout local = LayoutForExecutable("/opt/stagecap/bin/stagecap");
  CHECK(local.prefix == "/opt/stagecap");
  CHECK(local.data_dir == "/opt/stagecap/share/stagecap");
  CHECK(local.config_dir == "/opt/stagecap/etc/stagecap");
  const InstallLayout extracted = LayoutForExecutable("/tmp/root/usr/bin/../bin/stagecap");
  CHECK(extracted.prefix == "/tmp/root/usr");
  CHECK(extracted.data_dir == "/tmp/root/usr/share/stagecap");
  CHECK(extracted.config_dir ==
        "/tmp/root/usr/etc/stagecap");  // as `--prefix /tmp/root/usr` installs
}

TEST_CASE("install layout: the test binary runs from a build tree, not an install") {
  const fs::path exe = RunningExecutable();
  REQUIRE(!exe.empty());
  CHECK(exe.filename() == "test_core_misc");
  // build/tests/.. has no share/stagecap.
  CHECK(!InstalledLayout().has_value());
}

TEST_CASE("install layout: config files by name from STAGECAP_CONFIG_DIR") {
  const fs::path dir = testing::MakeTempDir("install_layout") / "etc";
  fs::create_directories(dir);
  std::ofstream(dir / "studio.yaml") << "studio: {name: x}\n";
  ::setenv("STAGECAP_CONFIG_DIR", dir.c_str(), 1);
  struct Unset {
    ~Unset() { ::unsetenv("STAGECAP_CONFIG_DIR"); }
  } unset;  // also when a REQUIRE below fails
  std::vector<fs::path> searched;
  CHECK(FindConfigFile("studio.yaml", &searched) == dir / "studio.yaml");
  REQUIRE(!searched.empty());
  CHECK(searched[0] == dir);
  // Not there: returned unchanged, so the caller's error names what was asked for.
  CHECK(FindConfigFile("missing.yaml") == "missing.yaml");
  CHECK(RequireConfigFile("studio.yaml") == dir / "studio.yaml");
  CHECK_THROWS_WITH(
      RequireConfigFile("missing.yaml"),
      Catch::Contains("missing.yaml: no such config file (also looked in " + dir.string()));
  // An existing path and an absolute one are never looked up.
  const fs::path here = dir / "studio.yaml";
  CHECK(FindConfigFile(here) == here);
  CHECK(FindConfigFile("/nonexistent/studio.yaml") == "/nonexistent/studio.yaml");
}

}  // namespace
}  // namespace stagecap
