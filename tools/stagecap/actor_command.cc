// stagecap actor build [--makehuman DIR] --out actor.yaml [--colors ...]
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "body/actor.h"
#include "body/makehuman.h"
#include "core/camera_ring.h"
#include "tools/stagecap/commands.h"
#include "tracking/tracker.h"

namespace stagecap::cli {
namespace {

struct ActorBuildArgs {
  std::string makehuman;
  std::string out;
  std::string colors;
  std::vector<std::string> assets;
  double height_scale = 1.0;
  std::string skeleton;
  bool no_shirt = false, barefoot = false;
  double trousers = 1.0;
};

void Build(const ActorBuildArgs& args) {
  Actor actor;
  if (args.makehuman.empty()) {
    DefaultActorOptions o;
    o.colors = args.colors;
    o.height_scale = args.height_scale;
    for (BodyMeshOptions* m : {&o.mesh, &o.low_res_mesh}) {
      m->shirt = !args.no_shirt;
      m->shoes = !args.barefoot;
      m->trouser_fraction = args.trousers;
    }
    if (!args.skeleton.empty()) {
      std::ifstream in(args.skeleton);
      if (!in) throw std::runtime_error(args.skeleton + ": cannot open");
      std::stringstream text;
      text << in.rdbuf();
      o.skeleton = Skeleton::FromYaml(text.str(), args.skeleton);
    }
    actor = BuildDefaultActor(o);
  } else {
    MakeHumanOptions o;
    o.colors = args.colors;
    if (!args.assets.empty()) o.assets = args.assets;
    actor = ImportMakeHuman(args.makehuman, o).actor;
  }
  RefineActorSogForTracking(&actor);
  SaveActor(actor, args.out);
  // Quality of the SoG: rest pose and arms down, three cameras.
  Eigen::VectorXd arms_down = actor.skeleton.RestPose();
  const int ls = actor.skeleton.JointIndex("l_shoulder"),
            rs = actor.skeleton.JointIndex("r_shoulder");
  arms_down(actor.skeleton.joint(ls).dofs[0]) = -1.0;
  arms_down(actor.skeleton.joint(rs).dofs[0]) = 1.0;
  CameraRingOptions ring;
  ring.num_cameras = 3;
  const SogCoverage cov =
      MeasureSogCoverage(actor, {actor.skeleton.RestPose(), arms_down}, MakeCameraRing(ring));
  const SkeletonState rest = actor.skeleton.ForwardKinematics(actor.skeleton.RestPose());
  fmt::print(
      "actor '{}': {} joints, {} DOFs, height {:.3f} m, mesh {} vertices / {} triangles, {} "
      "Gaussians, {} "
      "materials -> {}\nSoG: covers >= {:.1f}% of the rendered silhouette, <= {:.1f}% of it "
      "outside "
      "(2 poses x 3 cameras)\n",
      actor.name, actor.skeleton.num_joints(), actor.skeleton.num_dofs(),
      rest.world_p[actor.skeleton.JointIndex("head_top")].z(), actor.mesh.num_vertices(),
      actor.mesh.num_faces(), actor.sog.size(), actor.materials.size(), args.out,
      100 * cov.worst_coverage, 100 * cov.worst_spill);
}

}  // namespace

void RegisterActorCommand(CLI::App& app) {
  CLI::App* actor = app.add_subcommand("actor", "Build actor files");
  actor->require_subcommand(1);
  auto args = std::make_shared<ActorBuildArgs>();
  CLI::App* build = actor->add_subcommand(
      "build", "Build an actor: the generated default, or a MakeHuman export");
  build->add_option("--makehuman", args->makehuman,
                    "MakeHuman folder (base.obj, default.mhskel, assets/)");
  build->add_option("--asset", args->assets,
                    "MakeHuman asset under assets/ (repeatable; default: casual suit, "
                    "shoes, short hair, eyebrows)");
  build->add_option("--out", args->out, "actor.yaml to write (mesh and weights next to it)")
      ->required();
  build->add_option("--colors", args->colors,
                    "material colours, e.g. shirt=#3050a0,trousers=#202020");
  build->add_option("--height-scale", args->height_scale, "default actor: scale of the skeleton")
      ->capture_default_str();
  build->add_option("--skeleton", args->skeleton,
                    "default actor: skeleton YAML with the person's bone lengths (layout of "
                    "config/actor/skeleton.yaml, e.g. from `stagecap fit-skeleton`)");
  build->add_flag("--no-shirt", args->no_shirt, "default actor: bare torso and arms");
  build
      ->add_option("--trousers", args->trousers,
                   "default actor: trousers cover this fraction of the leg (0.35 = shorts, "
                   "0 = bare legs)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  build->add_flag("--barefoot", args->barefoot, "default actor: no shoes");
  build->callback([args] { Build(*args); });
}

}  // namespace stagecap::cli
