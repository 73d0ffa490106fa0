// Fuzz harness: stagecapd's service config (pipeline/service_config.h
// ParseServiceConfig): the studio keys plus the daemon's sections.
#include "fuzz_support.h"
#include "pipeline/service_config.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)ParseServiceConfig(std::string(fuzz::AsText(data, size)), "fuzz_service.yaml",
                             fuzz::ScratchDir());
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, "fuzz_service.yaml");
  }
  return 0;
}
