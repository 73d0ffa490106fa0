// Fuzz harness: external-detection messages (detection/external_detector.h
// ParseExternalDetection), as the ExternalDetector's socket receives them.
#include "detection/external_detector.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> kCameras = {"cam_01", "cam_02", "cam_03"};
  try {
    const auto [camera, pose] = ParseExternalDetection(std::string(fuzz::AsText(data, size)), kCameras);
    if (camera < 0 || camera >= static_cast<int>(kCameras.size())) std::abort();
    (void)FormatPoseLine(pose);
  } catch (const std::invalid_argument&) {
    // Named field; the detector counts the message as malformed and goes on.
  }
  return 0;
}
