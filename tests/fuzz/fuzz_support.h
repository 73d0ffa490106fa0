#pragma once
// Shared by the fuzz harnesses (tests/fuzz/*_fuzz.cc, one per reader of
// outside input). Each harness defines LLVMFuzzerTestOneInput: libFuzzer's
// entry point in a STAGECAP_FUZZ build, replay_main.cc's in every other
// build (which runs the checked-in seed and regression inputs under CTest).
//
// A harness passes when the reader returns or throws a std::exception; a
// crash, a sanitizer report, another exception type or an abort is a
// finding. Readers whose contract says their errors name the file also get
// ExpectNamed: an error that does not name it is a finding too.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>

namespace stagecap::fuzz {

// A scratch directory of this process (under the system's temporary
// directory, removed at exit), for readers that take a path.
const std::filesystem::path& ScratchDir();

// Writes `size` bytes to ScratchDir() / name (replacing it) and returns its path.
std::filesystem::path WriteInput(const std::string& name, std::string_view bytes);

// The text before and after the first `separator` (all of it and "" when absent).
std::pair<std::string_view, std::string_view> SplitOnce(std::string_view text,
                                                        std::string_view separator);

// Aborts (a finding) when the message of `e` does not contain `source`.
void ExpectNamed(const std::exception& e, std::string_view source);

inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace stagecap::fuzz
