#pragma once
// Triangle meshes of the actor: vertices (metres, world frame at rest),
// per-vertex normals and texture coordinates, triangles with a material label
// per face. Texture coordinates are in metres on the surface (u around, v
// along a limb), so fabric patterns keep a physical scale on every part.
//
// OBJ import/export: `v`, `vt`, `vn`, `f` (triangles, quads and polygons,
// fan-triangulated; negative indices allowed), `g`/`o` groups, `usemtl`.
// Errors (broken indices, malformed numbers) throw MeshError naming the file
// and line.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace stagecap {

class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Mesh {
  Eigen::Matrix3Xd vertices;  // 3 x V, metres
  Eigen::Matrix3Xd normals;   // 3 x V, unit (may be empty until ComputeNormals)
  Eigen::Matrix2Xd uvs;       // 2 x V, metres on the surface (may be empty)
  Eigen::Matrix3Xi faces;     // 3 x F, vertex indices, counter-clockwise seen from outside
  std::vector<std::uint8_t> face_label;  // F material labels (0 = background / unlabelled)
  // Closed parts ("components" of the surface): part index per face and
  // names. The inside test uses each part's closed surface.
  std::vector<int> face_part;
  std::vector<std::string> part_names;

  int num_vertices() const { return static_cast<int>(vertices.cols()); }
  int num_faces() const { return static_cast<int>(faces.cols()); }

  // Appends `other` (indices shifted, parts renumbered).
  void Append(const Mesh& other);
  // Area-weighted vertex normals from the faces.
  void ComputeNormals();
  // Throws MeshError when an index is out of range or sizes disagree.
  void Validate(const std::string& source) const;
};

// True when p lies inside the closed surface of any part (ray parity along
// three directions, majority vote, so grazing rays do not decide alone).
bool IsInsideMesh(const Mesh& mesh, const Eigen::Vector3d& p);

struct ObjData {
  Mesh mesh;                               // fan-triangulated
  std::vector<std::string> face_group;     // group name per triangle ("" if none)
  std::vector<std::string> face_material;  // usemtl per triangle
  std::vector<std::vector<int>> polygons;  // the original polygons (vertex indices)
  std::vector<int> polygon_of_triangle;
};

ObjData ReadObj(const std::filesystem::path& path);
// Writes vertices, uvs, normals, and faces grouped by part with `usemtl
// label_<n>`.
void WriteObj(const Mesh& mesh, const std::filesystem::path& path);

}  // namespace stagecap
