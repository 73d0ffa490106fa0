#include "support/shared_data.h"

#include <cstdlib>

namespace stagecap::testing {

std::optional<std::filesystem::path> SharedDataDir() {
  std::filesystem::path root = STAGECAP_SHARED_DATA_DIR;
  if (const char* env = std::getenv("STAGECAP_SHARED_DATA"); env != nullptr && *env != '\0') {
    root = env;
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(root, ec)) return std::nullopt;
  return std::filesystem::weakly_canonical(root, ec);
}

std::optional<std::filesystem::path> SharedDataPath(const std::string& relative) {
  auto root = SharedDataDir();
  if (!root) return std::nullopt;
  std::filesystem::path p = *root / relative;
  std::error_code ec;
  if (!std::filesystem::exists(p, ec)) return std::nullopt;
  return p;
}

std::filesystem::path SourceDir() { return STAGECAP_SOURCE_DIR; }
std::filesystem::path BinaryDir() { return STAGECAP_BINARY_DIR; }

std::filesystem::path MakeTempDir(const std::string& name) {
  std::filesystem::path dir = BinaryDir() / "test_tmp" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace stagecap::testing
