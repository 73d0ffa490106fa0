// Benchmark of the body model's hot paths, one core, printed (never asserted):
// label-map rendering (full and reduced mesh, 640x480 and 160x120), colour
// rendering, skinning, SoG projection and SoG label splatting per camera.
//
//   build/bin/bench_body [--actor actor.yaml] [--repeat N]
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>

#include <fmt/format.h>

#include "body/actor.h"
#include "core/camera_ring.h"

using namespace stagecap;

namespace {

double TimeMs(int repeat, const std::function<void()>& fn) {
  fn();  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < repeat; ++i) fn();
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::milli>(t1 - t0).count() / repeat;
}

Camera Scaled(const Camera& c, int width, int height) {
  Camera s = c;
  const double k = static_cast<double>(width) / c.width;
  s.width = width;
  s.height = height;
  s.fx *= k;
  s.fy *= k;
  s.cx = (c.cx + 0.5) * k - 0.5;
  s.cy = (c.cy + 0.5) * k - 0.5;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string actor_path;
  int repeat = 200;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--actor" && i + 1 < argc)
      actor_path = argv[++i];
    else if (a == "--repeat" && i + 1 < argc)
      repeat = std::stoi(argv[++i]);
    else {
      fmt::print(stderr, "usage: bench_body [--actor actor.yaml] [--repeat N]\n");
      return 2;
    }
  }
  const Actor actor = actor_path.empty() ? BuildDefaultActor() : LoadActor(actor_path);
  const Camera cam640 = MakeCameraRing(CameraRingOptions{})[1];
  const Camera cam160 = Scaled(cam640, 160, 120);
  Eigen::VectorXd q = actor.skeleton.RestPose();
  q(actor.skeleton.joint(actor.skeleton.JointIndex("l_shoulder")).dofs[0]) = -1.2;
  q(actor.skeleton.joint(actor.skeleton.JointIndex("r_shoulder")).dofs[0]) = 1.2;
  q(actor.skeleton.joint(actor.skeleton.JointIndex("l_knee")).dofs[0]) = 0.4;
  const SkeletonState st = actor.skeleton.ForwardKinematics(q);
  PosedMesh full, low;
  actor.PoseMesh(st, &full);
  actor.PoseMesh(st, &low, true);
  const bool have_low = actor.low_res_mesh.num_vertices() > 0;

  fmt::print(
      "actor '{}': mesh {} vertices / {} triangles; reduced mesh {} triangles; {} Gaussians; {} "
      "repeats, 1 core\n",
      actor.name, actor.mesh.num_vertices(), actor.mesh.num_faces(), actor.low_res_mesh.num_faces(),
      actor.sog.size(), repeat);
  fmt::print("{:<52} {:>10}\n", "stage (per camera)", "ms");
  auto row = [](const std::string& name, double ms) { fmt::print("{:<52} {:>10.4f}\n", name, ms); };
  Lighting light;
  light.lights.push_back(Light{});
  RenderTarget t;
  row("FK (26 joints)", TimeMs(repeat * 10, [&] {
        volatile auto s = actor.skeleton.ForwardKinematics(q);
        (void)s;
      }));
  row("skinning, full mesh", TimeMs(repeat, [&] { actor.PoseMesh(st, &full); }));
  if (have_low)
    row("skinning, reduced mesh", TimeMs(repeat, [&] { actor.PoseMesh(st, &low, true); }));
  row("label map 640x480, full mesh", TimeMs(repeat, [&] {
        t.Reset(640, 480, false, true);
        RenderMesh(cam640, actor.View(full), light, &t);
      }));
  row("label map 160x120, full mesh", TimeMs(repeat, [&] {
        t.Reset(160, 120, false, true);
        RenderMesh(cam160, actor.View(full), light, &t);
      }));
  if (have_low) {
    row("label map 160x120, reduced mesh (no skinning)", TimeMs(repeat, [&] {
          t.Reset(160, 120, false, true);
          RenderMesh(cam160, actor.View(low, true), light, &t);
        }));
    row("label map 160x120, reduced mesh incl. skinning", TimeMs(repeat, [&] {
          actor.PoseMesh(st, &low, true);
          t.Reset(160, 120, false, true);
          RenderMesh(cam160, actor.View(low, true), light, &t);
        }));
    // The pose prior's path: vertices projected once, labels only, into the
    // body's box (RasterizeMeshLabels, what RenderPosePrior runs per sample).
    ProjectedVertices pv;
    if (ProjectMeshVertices(cam160, low.vertices, &pv)) {
      row("prior's label raster 160x120, reduced mesh, projected", TimeMs(repeat * 10, [&] {
            t.Reset(160, 120, false, true);
            RasterizeMeshLabels(cam160, actor.View(low, true), pv, cv::Point(0, 0), &t);
          }));
      row("prior's vertex projection 160x120, reduced mesh",
          TimeMs(repeat * 10, [&] { ProjectMeshVertices(cam160, low.vertices, &pv); }));
    }
  }
  row("colour+labels 640x480, full mesh, textured", TimeMs(std::max(1, repeat / 10), [&] {
        t.Reset(640, 480, true, true);
        RenderMesh(cam640, actor.View(full), light, &t);
      }));
  std::vector<Gaussian2d> g2;
  row("SoG projection", TimeMs(repeat * 10, [&] { ProjectSog(actor.sog, st, cam640, &g2); }));
  cv::Mat labels(120, 160, CV_8U);
  row("SoG label splat 160x120 incl. FK + projection", TimeMs(repeat * 10, [&] {
        const SkeletonState s = actor.skeleton.ForwardKinematics(q);
        ProjectSog(actor.sog, s, cam160, &g2);
        SplatSogLabels(g2, &labels);
      }));
  return 0;
}
