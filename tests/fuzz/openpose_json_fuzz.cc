// Fuzz harness: OpenPose keypoint JSON (io/openpose.h ReadOpenPoseJson).
#include "fuzz_support.h"
#include "io/openpose.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::WriteInput("frame_keypoints.json", fuzz::AsText(data, size));
  try {
    (void)ReadOpenPoseJson(path);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
