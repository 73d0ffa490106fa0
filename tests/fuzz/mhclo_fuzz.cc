// Fuzz harness: MakeHuman .mhclo asset bindings (body/makehuman.h ReadMhclo),
// against a base mesh of 100 vertices.
#include "body/makehuman.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::WriteInput("input.mhclo", fuzz::AsText(data, size));
  try {
    (void)ReadMhclo(path, 100);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
