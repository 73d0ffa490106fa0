// Fuzz harness: calibration board YAML (calibration/board.h ReadBoardYaml).
#include "calibration/board.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::WriteInput("board.yaml", fuzz::AsText(data, size));
  try {
    (void)ReadBoardYaml(path);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
