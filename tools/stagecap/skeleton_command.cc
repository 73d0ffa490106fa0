// stagecap fit-skeleton --poses FILE --out skeleton.yaml [--frames N]
//
// Bone lengths of a person from a pose file with 3D joints (SPEC.md JSONL,
// e.g. triangulated detections or an imported reference): the default
// skeleton's offsets scaled to the median measured segment lengths. The
// output is the layout of config/actor/skeleton.yaml, ready for
// `stagecap actor build --skeleton`.
#include <fstream>

#include <fmt/format.h>

#include "io/pose_jsonl.h"
#include "tools/stagecap/commands.h"
#include "tracking/skeleton_fit.h"

namespace stagecap::cli {
namespace {

struct FitSkeletonArgs {
  std::string poses, out;
  int frames = -1;
  int min_frames = 3;
};

void Run(const FitSkeletonArgs& a) {
  const std::vector<PoseFrame> poses = ReadPoseFile(a.poses);
  std::vector<CanonicalTargets> targets;
  for (const PoseFrame& p : poses) {
    if (a.frames >= 0 && static_cast<int>(targets.size()) >= a.frames) break;
    targets.push_back(TargetsFromPoseFrame(p));
  }
  if (targets.empty()) throw std::runtime_error(a.poses + ": no frames");
  BoneLengthReport report;
  const Skeleton fitted =
      FitBoneLengthsToTargets(Skeleton::Default(), targets, a.min_frames, &report);
  if (report.segments.empty()) {
    throw std::runtime_error(
        fmt::format("{}: no segment seen in {} frames (needs pairs like l_shoulder/l_elbow)",
                    a.poses, a.min_frames));
  }
  fmt::print("{:<16} {:>9} {:>9} {:>7} {:>7}\n", "segment", "default_m", "fitted_m", "ratio",
             "frames");
  for (const auto& s : report.segments) {
    fmt::print("{:<16} {:>9.3f} {:>9.3f} {:>7.3f} {:>7}\n", s.name, s.rest_m, s.fitted_m,
               s.fitted_m / s.rest_m, s.frames);
  }
  std::ofstream out(a.out, std::ios::trunc);
  if (!out) throw std::runtime_error(a.out + ": cannot write");
  out << "# Bone lengths fitted by `stagecap fit-skeleton` to " << a.poses << "\n"
      << fitted.ToYaml();
  if (!out) throw std::runtime_error(a.out + ": write failed");
  const SkeletonState rest = fitted.ForwardKinematics(fitted.RestPose());
  fmt::print("height {:.3f} m (head top at rest) -> {}\n",
             rest.world_p[fitted.JointIndex("head_top")].z(), a.out);
}

}  // namespace

void RegisterFitSkeletonCommand(CLI::App& app) {
  auto a = std::make_shared<FitSkeletonArgs>();
  CLI::App* c = app.add_subcommand("fit-skeleton",
                                   "Bone lengths of a person from a pose file with 3D joints");
  c->add_option("--poses", a->poses, "pose file (SPEC.md JSONL, 3D joints)")->required();
  c->add_option("--out", a->out, "skeleton YAML to write")->required();
  c->add_option("--frames", a->frames, "use the first N frames (default all)");
  c->add_option("--min-frames", a->min_frames, "frames a segment must be seen in")
      ->capture_default_str();
  c->callback([a] { Run(*a); });
}

}  // namespace stagecap::cli
