// Fuzz harness: pose files, one JSON object per line (io/pose_jsonl.h
// ParsePoseLine), every line of the input.
#include <string>

#include "fuzz_support.h"
#include "io/pose_jsonl.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view rest = fuzz::AsText(data, size);
  int line_number = 0;
  while (!rest.empty()) {
    const auto [line, after] = fuzz::SplitOnce(rest, "\n");
    rest = after;
    ++line_number;
    try {
      const PoseFrame pose = ParsePoseLine(std::string(line), "fuzz.jsonl", line_number);
      (void)FormatPoseLine(pose);
    } catch (const std::exception& e) {
      fuzz::ExpectNamed(e, "fuzz.jsonl");
    }
  }
  return 0;
}
