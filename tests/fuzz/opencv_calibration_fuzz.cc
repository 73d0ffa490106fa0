// Fuzz harness: OpenCV FileStorage calibrations (core/calibration_io.h
// ReadOpenCvCalibration), YAML and JSON (the first byte picks).
#include "core/calibration_io.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string name = data[0] % 2 ? "input.json" : "input.yaml";
  const auto path = fuzz::WriteInput(name, fuzz::AsText(data + 1, size - 1));
  try {
    (void)ReadOpenCvCalibration(path, Eigen::Vector2i(640, 480));
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
