// Fuzz harness: BVH motion files (body/bvh.h ParseBvh), then what a scenario
// does with a clip: FK, the joint map's detection and, for short clips, the
// retarget onto the default skeleton, and the export back to text.
#include <algorithm>
#include <string>
#include <vector>

#include "body/bvh.h"
#include "body/retarget.h"
#include "body/skeleton.h"
#include "fuzz_support.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  BvhClip clip;
  try {
    clip = ParseBvh(std::string(fuzz::AsText(data, size)), "fuzz.bvh");
  } catch (const BvhError& e) {
    fuzz::ExpectNamed(e, "fuzz.bvh");
    return 0;
  }
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  clip.ForwardKinematics(-1, &R, &p);
  for (int f = 0; f < std::min(clip.num_frames(), 4); ++f) clip.ForwardKinematics(f, &R, &p);
  (void)FormatBvh(clip);
  if (clip.num_frames() <= 4) {
    try {
      const JointMap map = DetectJointMap(clip);
      (void)Retarget(clip, Skeleton::Default(), map);
    } catch (const std::runtime_error&) {
      // Unmapped pelvis or legs: reported to the user, not a crash.
    }
  }
  return 0;
}
