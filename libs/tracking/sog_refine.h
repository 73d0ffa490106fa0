#pragma once
// Refines an actor's SoG body against its own mesh: the Gaussians'
// offsets (joint frame, metres) and sigmas (metres) that maximise the
// tracker's SoG overlap energy (energy.h) between the model at known poses
// and label images rendered from the actor's mesh at those poses, over a
// ring of virtual cameras. Stoll et al. build their body model the same way
// (the energy of the tracker, at known poses). FitSogToMesh's geometric fit
// (body/sog.h) does not peak where the mesh's labels are: on clean mesh
// labels the tracker's optimum sat 2.2 cm (mean joint error) off the true
// pose, with E(optimum) > E(truth).
//
// Deterministic for a given seed. The labels, materials and joints of the
// Gaussians are kept; only offsets and sigmas move, each penalised for
// leaving the geometric fit (a quadratic prior) so that a Gaussian seen in
// no training view stays where it was.

#include <cstdint>

#include "body/actor.h"
#include "tracking/energy.h"

namespace stagecap {

struct SogRefineOptions {
  int poses = 12;             // training poses: the rest pose and random ones, >= 1
  double pose_spread = 0.35;  // std of the random poses' rotation DOFs, radians, >= 0
  int cameras = 6;            // ring of virtual cameras around the actor, >= 1
  int width = 640, height = 480;
  int iterations = 150;  // L-BFGS iterations, >= 1
  // Prior keeping each Gaussian near its geometric fit: weight x mean over
  // Gaussians of |d offset|^2 / offset_scale^2 + (d log sigma)^2.
  double prior_weight = 2e-4;
  double offset_scale_m = 0.03;
  double min_sigma_m = 0.01;
  SogEnergyOptions energy;  // as the tracker uses it
  std::uint64_t seed = 1;
  bool Check() const;
};

struct SogRefineSummary {
  double energy_before = 0, energy_after = 0;  // mean E over the training views
  double mean_offset_change_m = 0;
  double mean_sigma_ratio = 1;  // mean of sigma_after / sigma_before
  int iterations = 0;
};

// Returns the refined body (actor.sog with new offsets and sigmas). Needs a
// mesh (actor.mesh non-empty).
SogBody RefineSogToMesh(const Actor& actor, const SogRefineOptions& options = {},
                        SogRefineSummary* summary = nullptr);

// Refines actor->sog in place unless actor->sog_refined (or the actor has no
// mesh to refine against), sets sog_refined and logs the figures; returns
// whether it refined. Costs about 2 s on 2 cores for the default actor.
bool EnsureSogRefined(Actor* actor, const SogRefineOptions& options = {});

}  // namespace stagecap
