#pragma once
// The default actor's body, generated around a skeleton at rest (no outside
// asset): a torso of superelliptic cross-sections, tubes for neck, arms and
// legs that run through the elbows and knees (so skinning can bend them
// smoothly), ellipsoids for head and hands, and shoes. Each part is a closed
// surface; parts overlap at the joints. Clothing regions: short-sleeved
// shirt, trousers, shoes, hair on the head, skin elsewhere.
// Scales with the skeleton's bone lengths.

#include "body/mesh.h"
#include "body/skeleton.h"

namespace stagecap {

struct BodyMeshOptions {
  int ring_segments = 32;         // vertices around a limb, >= 6
  double samples_per_m = 60;      // rings per metre along limbs and torso, > 0
  double girth_scale = 1.0;       // all radii, > 0 (heavier / slimmer actor)
  double sleeve_fraction = 0.55;  // shirt covers this fraction of the upper arm, [0, 2]
  // Clothing layout (which faces get which material label):
  bool shirt = true;              // false: bare torso and arms (skin)
  double trouser_fraction = 1.0;  // trousers cover this fraction of the leg from the hip, [0, 1]
                                  // (0.35 = shorts; the rest of the leg is skin)
  bool shoes = true;              // false: barefoot (feet are skin)
  bool Check() const;
};

// A reduced version for fast label rendering (pose prior): ~1.5k triangles.
BodyMeshOptions LowResBodyMeshOptions();

Mesh GenerateBodyMesh(const Skeleton& skeleton, const BodyMeshOptions& options = {});

}  // namespace stagecap
