// Fuzz harness: joint map YAML (body/retarget.h ParseJointMapYaml), resolved
// against the default skeleton and a two-joint clip.
#include "body/bvh.h"
#include "body/retarget.h"
#include "body/skeleton.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const BvhClip clip = ParseBvh(
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
      " JOINT LeftUpLeg\n {\n  OFFSET 1 -1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 -4 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
      "0 1 0 0 0 0\n",
      "clip.bvh");
  JointMap map;
  try {
    map = ParseJointMapYaml(std::string(fuzz::AsText(data, size)), "fuzz_map.yaml");
  } catch (const std::exception& e) {
    fuzz::ExpectNamed(e, "fuzz_map.yaml");
    return 0;
  }
  try {
    (void)ResolveJointMap(map, Skeleton::Default(), clip);
  } catch (const std::runtime_error&) {
    // An entry naming no joint of ours, or no pelvis: reported, not a crash.
  }
  return 0;
}
