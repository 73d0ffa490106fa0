// Fuzz harness: studio configs (acquisition/studio_config.h
// ParseStudioConfig), then the devices they describe (not opened).
#include "acquisition/studio_config.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const StudioConfig config = ParseStudioConfig(std::string(fuzz::AsText(data, size)),
                                                  "fuzz_studio.yaml", fuzz::ScratchDir());
    (void)StudioCameras(config);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, "fuzz_studio.yaml");
  }
  return 0;
}
