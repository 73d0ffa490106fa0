#pragma once
// Test support: locating ../shared/data and skipping cleanly without it.
//
// ../shared/data exists for developers and CI, not for users. A test that
// needs it starts with STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single");
// when the folder is absent it prints "SKIPPED: ..." (CTest reports the test
// as skipped, see stagecap_add_test) and returns. STAGECAP_SHARED_DATA
// overrides the location.

#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

namespace stagecap::testing {

// The shared data root, or nullopt when it does not exist.
std::optional<std::filesystem::path> SharedDataDir();
// <root>/<relative> when it exists, else nullopt.
std::optional<std::filesystem::path> SharedDataPath(const std::string& relative);

std::filesystem::path SourceDir();
std::filesystem::path BinaryDir();
// A fresh, empty directory under the build tree for this test's files.
std::filesystem::path MakeTempDir(const std::string& name);

}  // namespace stagecap::testing

#define STAGECAP_REQUIRE_SHARED_DATA(relative)                                   \
  ([&]() -> std::filesystem::path {                                              \
    auto p = ::stagecap::testing::SharedDataPath(relative);                      \
    if (!p) {                                                                    \
      std::cout << "SKIPPED: ../shared/data/" << (relative)                      \
                << " is absent (developer/CI data; set STAGECAP_SHARED_DATA)\n"; \
      return {};                                                                 \
    }                                                                            \
    return *p;                                                                   \
  }())
