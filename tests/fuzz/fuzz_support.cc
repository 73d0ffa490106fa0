#include "fuzz_support.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <system_error>

#include <unistd.h>

#include "core/logging.h"

namespace stagecap::fuzz {
namespace {

struct Scratch {
  std::filesystem::path dir;
  Scratch() {
    dir = std::filesystem::temp_directory_path() /
          ("stagecap_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
};

// Readers log what they reject; at millions of inputs that is only noise.
const bool kQuiet = [] {
  SetLogLevel(spdlog::level::off);
  return true;
}();

}  // namespace

const std::filesystem::path& ScratchDir() {
  static Scratch scratch;
  return scratch.dir;
}

std::filesystem::path WriteInput(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = ScratchDir() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

std::pair<std::string_view, std::string_view> SplitOnce(std::string_view text,
                                                        std::string_view separator) {
  const std::size_t at = text.find(separator);
  if (at == std::string_view::npos) return {text, {}};
  return {text.substr(0, at), text.substr(at + separator.size())};
}

void ExpectNamed(const std::exception& e, std::string_view source) {
  if (std::string_view(e.what()).find(source) != std::string_view::npos) return;
  std::fprintf(stderr, "fuzz: the error does not name '%.*s': %s\n",
               static_cast<int>(source.size()), source.data(), e.what());
  std::abort();
}

}  // namespace stagecap::fuzz
