// Fuzz harness: Wavefront OBJ meshes (body/mesh.h ReadObj), the actor's mesh
// and MakeHuman's base mesh and assets.
#include "body/mesh.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fuzz::WriteInput("input.obj", fuzz::AsText(data, size));
  try {
    (void)ReadObj(path);
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, path.string());
  }
  return 0;
}
