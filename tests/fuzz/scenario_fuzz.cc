// Fuzz harness: simulator scenarios (sim/scenario.h ParseScenario). Parsing
// only: building the Simulator reads the clips and meshes the scenario names.
#include "fuzz_support.h"
#include "sim/scenario.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)ParseScenario(std::string(fuzz::AsText(data, size)), "fuzz_scenario.yaml");
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, "fuzz_scenario.yaml");
  }
  return 0;
}
