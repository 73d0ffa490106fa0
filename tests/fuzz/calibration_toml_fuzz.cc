// Fuzz harness: calibration TOML (core/calibration_io.h ParseCalibrationToml),
// then what every user of a calibration does: project and unproject a point.
#include "core/calibration_io.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<Camera> cameras;
  try {
    cameras = ParseCalibrationToml(fuzz::AsText(data, size), "fuzz_calib.toml");
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, "fuzz_calib.toml");
    return 0;
  }
  for (const Camera& c : cameras) {
    const auto uv = c.Project(Eigen::Vector3d(0.1, 0.2, 1.5));
    (void)c.CastRay(uv ? *uv : Eigen::Vector2d(0.5 * c.width, 0.5 * c.height));
  }
  (void)FormatCalibrationToml(cameras);
  return 0;
}
