#include "sim/room.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/yaml_map.h"

namespace stagecap {

MeshView RoomSurface::View(const PosedMesh* posed) const {
  MeshView v;
  v.vertices_world = posed != nullptr ? &posed->vertices : &mesh.vertices;
  v.normals_world = posed != nullptr ? &posed->normals : &mesh.normals;
  v.uvs_m = &mesh.uvs;
  v.faces = &mesh.faces;
  v.face_label = &mesh.face_label;
  v.textures = &textures;
  v.texture_tile_m = texture_tile_m;
  v.cull_back_faces = true;
  return v;
}

namespace {

// A grid quad: origin + u * [0, lu] + v * [0, lv], normal u x v.
Mesh Quad(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
          double lu, double lv, double cell) {
  const int nu = std::max(1, static_cast<int>(std::ceil(lu / cell)));
  const int nv = std::max(1, static_cast<int>(std::ceil(lv / cell)));
  Mesh m;
  m.vertices.resize(3, (nu + 1) * (nv + 1));
  m.uvs.resize(2, (nu + 1) * (nv + 1));
  m.normals.resize(3, (nu + 1) * (nv + 1));
  const Eigen::Vector3d n = u.cross(v).normalized();
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const int k = j * (nu + 1) + i;
      const double a = lu * i / nu, b = lv * j / nv;
      m.vertices.col(k) = origin + a * u + b * v;
      m.uvs.col(k) = Eigen::Vector2d(a, b);
      m.normals.col(k) = n;
    }
  m.faces.resize(3, 2 * nu * nv);
  int f = 0;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const int a = j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
      m.faces.col(f++) = Eigen::Vector3i(a, b, d);
      m.faces.col(f++) = Eigen::Vector3i(a, d, c);
    }
  m.face_label.assign(m.faces.cols(), 0);
  m.face_part.assign(m.faces.cols(), 0);
  m.part_names = {"room"};
  return m;
}

}  // namespace

cv::Mat GenerateSurfaceTexture(const SurfaceSpec& spec, std::uint64_t seed, int size) {
  cv::Mat tex(size, size, CV_32FC3);
  std::mt19937_64 rng(seed);
  if (spec.pattern == "image") {
    const bool hdr = std::filesystem::path(spec.image).extension() == ".exr";
    if (hdr) setenv("OPENCV_IO_ENABLE_OPENEXR", "1", 0);  // OpenCV reads EXR only when enabled
    cv::Mat img = cv::imread(spec.image, hdr ? cv::IMREAD_UNCHANGED : cv::IMREAD_COLOR);
    if (img.empty()) throw ConfigError(spec.image + ": cannot read the image");
    if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
    if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
    cv::resize(img, img, cv::Size(size, size), 0, 0, cv::INTER_AREA);
    if (hdr) {
      // Linear radiance: scale so the 99th percentile maps to 1 (a simple exposure).
      img.convertTo(img, CV_32FC3);
      cv::Mat flat = img.reshape(1, 1).clone();
      cv::sort(flat, flat, cv::SORT_ASCENDING);
      const float p99 =
          std::max(1e-6f, flat.at<float>(0, static_cast<int>(0.99 * (flat.cols - 1))));
      img *= 1.0f / p99;
      cv::min(img, 1.0, img);
      cv::cvtColor(img, tex, cv::COLOR_BGR2RGB);
    } else {
      img.convertTo(img, CV_32FC3, 1.0 / 255);
      cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
      cv::pow(img, 2.2, tex);  // approximately linear
    }
    return tex;
  }
  const cv::Vec3f base(spec.color.x(), spec.color.y(), spec.color.z());
  tex.setTo(base);
  std::normal_distribution<float> n01(0.f, 1.f);
  std::uniform_real_distribution<float> u01(0.f, 1.f);
  if (spec.pattern == "tiles") {
    // The tile covers `tile_m`: one grout border per tile.
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const bool grout = x < size / 40 || y < size / 40;
        tex.at<cv::Vec3f>(y, x) = grout ? base * 0.55f : base * (0.95f + 0.05f * n01(rng));
      }
  } else if (spec.pattern == "clutter") {
    // Shelves, posters, boxes: random rectangles of random colours.
    for (int i = 0; i < 60; ++i) {
      const int w = static_cast<int>(size * (0.05 + 0.25 * u01(rng))),
                h = static_cast<int>(size * (0.05 + 0.3 * u01(rng)));
      const int x = static_cast<int>((size - w) * u01(rng)),
                y = static_cast<int>((size - h) * u01(rng));
      // One draw a statement: a call's argument order is unspecified (GCC draws the
      // last first, Clang the first); this is GCC's order, so sessions stay the same.
      const float c2 = u01(rng), c1 = u01(rng), c0 = u01(rng);
      const cv::Vec3f c(c0, c1, c2);
      cv::rectangle(tex, cv::Rect(x, y, w, h), cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
      if (u01(rng) < 0.3) cv::rectangle(tex, cv::Rect(x, y, w, h), cv::Scalar(0.05, 0.05, 0.05), 2);
    }
  }
  // Fine noise everywhere.
  cv::Mat noise(size, size, CV_32FC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(0.03));
  tex += noise;
  cv::max(tex, 0.0, tex);
  cv::min(tex, 1.0, tex);
  return tex;
}

Mesh BoxMesh(const Eigen::Vector3d& size) {
  const double hx = 0.5 * size.x(), hy = 0.5 * size.y(), h = size.z();
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  Mesh m;
  // Outward normals: u x v points out of the box.
  m.Append(Quad({-hx, -hy, 0}, X, Z, 2 * hx, h, 0.5));       // -y face: X x Z = -Y
  m.Append(Quad({hx, hy, 0}, -X, Z, 2 * hx, h, 0.5));        // +y face
  m.Append(Quad({-hx, hy, 0}, -Y, Z, 2 * hy, h, 0.5));       // -x face: -Y x Z = -X
  m.Append(Quad({hx, -hy, 0}, Y, Z, 2 * hy, h, 0.5));        // +x face
  m.Append(Quad({-hx, -hy, h}, X, Y, 2 * hx, 2 * hy, 0.5));  // top: X x Y = Z
  m.Append(Quad({-hx, hy, 0}, X, -Y, 2 * hx, 2 * hy, 0.5));  // bottom: X x -Y = -Z
  m.ComputeNormals();
  return m;
}

std::vector<RoomSurface> BuildRoom(const ScenarioRoom& room, std::uint64_t seed, double cell_m) {
  const double hx = 0.5 * room.size_m.x(), hy = 0.5 * room.size_m.y(), h = room.size_m.z();
  std::vector<RoomSurface> out;
  RoomSurface floor;
  floor.mesh = Quad({-hx, -hy, 0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 2 * hx,
                    2 * hy, cell_m);
  floor.textures = {GenerateSurfaceTexture(room.floor, seed)};
  floor.texture_tile_m = room.floor.pattern == "tiles" ? room.floor.tile_m : 2.0;
  out.push_back(std::move(floor));
  RoomSurface walls;
  const Eigen::Vector3d Z = Eigen::Vector3d::UnitZ();
  // Inward-facing walls (normal u x v points into the room).
  walls.mesh.Append(
      Quad({hx, -hy, 0}, -Eigen::Vector3d::UnitX(), Z, 2 * hx, h, cell_m));               // y = -hy
  walls.mesh.Append(Quad({-hx, hy, 0}, Eigen::Vector3d::UnitX(), Z, 2 * hx, h, cell_m));  // y = +hy
  walls.mesh.Append(
      Quad({-hx, -hy, 0}, Eigen::Vector3d::UnitY(), Z, 2 * hy, h, cell_m));               // x = -hx
  walls.mesh.Append(Quad({hx, hy, 0}, -Eigen::Vector3d::UnitY(), Z, 2 * hy, h, cell_m));  // x = +hx
  walls.mesh.ComputeNormals();
  walls.textures = {GenerateSurfaceTexture(room.walls, seed + 1)};
  walls.texture_tile_m = room.walls.pattern == "tiles" ? room.walls.tile_m : 3.0;
  out.push_back(std::move(walls));
  return out;
}

}  // namespace stagecap
