// Fuzz harness: TRC marker files (io/trc.h ReadTrc; Pose2Sim's 3D output).
#include "fuzz_support.h"
#include "io/trc.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::WriteInput("input.trc", fuzz::AsText(data, size));
  try {
    (void)ReadTrc(path);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
