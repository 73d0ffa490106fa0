#include "body/actor.h"

#include <fstream>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "core/options.h"

namespace stagecap {

int Actor::MaxLabel() const {
  int m = 0;
  for (const Material& mat : materials) m = std::max(m, static_cast<int>(mat.label));
  return m;
}

void Actor::GenerateTextures() {
  textures.assign(MaxLabel() + 1, cv::Mat());
  label_colors.assign(MaxLabel() + 1, Eigen::Vector3d::Constant(0.5));
  for (const Material& m : materials) {
    textures[m.label] = GenerateTexture(m);
    label_colors[m.label] = m.color_rgb;
  }
}

void Actor::PoseMesh(const SkeletonState& state, PosedMesh* out, bool low_res) const {
  PoseMesh(state, skeleton.ForwardKinematics(skeleton.RestPose()), out, low_res);
}

void Actor::PoseMesh(const SkeletonState& state, const SkeletonState& rest, PosedMesh* out,
                     bool low_res) const {
  const Mesh& m = low_res && low_res_mesh.num_vertices() > 0 ? low_res_mesh : mesh;
  const SkinWeights& w = low_res && low_res_mesh.num_vertices() > 0 ? low_res_weights : weights;
  SkinMesh(m, w, rest, state, &out->vertices, &out->normals);
}

MeshView Actor::View(const PosedMesh& posed, bool low_res) const {
  const Mesh& m = low_res && low_res_mesh.num_vertices() > 0 ? low_res_mesh : mesh;
  MeshView v;
  v.vertices_world = &posed.vertices;
  v.normals_world = posed.normals.cols() == posed.vertices.cols() ? &posed.normals : nullptr;
  v.uvs_m = m.uvs.cols() == m.num_vertices() ? &m.uvs : nullptr;
  v.faces = &m.faces;
  v.face_label = &m.face_label;
  v.textures = textures.empty() ? nullptr : &textures;
  v.flat_color = label_colors.empty() ? nullptr : &label_colors;
  return v;
}

bool DefaultActorOptions::Check() const {
  STAGECAP_CHECK_OPTION(mesh.Check());
  STAGECAP_CHECK_OPTION(low_res_mesh.Check());
  STAGECAP_CHECK_OPTION(skinning.Check());
  STAGECAP_CHECK_OPTION(sog.Check());
  STAGECAP_CHECK_OPTION_GT(height_scale, 0.0);
  if (skeleton) {  // the generated mesh is built around the default's joints
    STAGECAP_CHECK_OPTION_EQ(skeleton->num_joints(), Skeleton::Default().num_joints());
    for (const Joint& j : Skeleton::Default().joints())
      STAGECAP_CHECK_OPTION_GE(skeleton->JointIndex(j.name), 0);
  }
  return true;
}

Actor BuildDefaultActor(const DefaultActorOptions& o) {
  ThrowIfInvalid(o, "DefaultActorOptions");
  Actor a;
  a.name = "default";
  a.skeleton = o.skeleton ? *o.skeleton : Skeleton::Default();
  if (o.height_scale != 1.0) a.skeleton.Scale(o.height_scale);
  a.materials = DefaultMaterials();
  if (!o.colors.empty()) ApplyColorOverrides(o.colors, &a.materials);
  a.mesh = GenerateBodyMesh(a.skeleton, o.mesh);
  a.weights = ComputeBoneHeatWeights(a.mesh, a.skeleton, o.skinning);
  a.low_res_mesh = GenerateBodyMesh(a.skeleton, o.low_res_mesh);
  a.low_res_weights = ComputeBoneHeatWeights(a.low_res_mesh, a.skeleton, o.skinning);
  a.sog = FitSogToMesh(a.mesh, a.weights, a.skeleton, a.materials, o.sog);
  a.GenerateTextures();
  return a;
}

SogCoverage MeasureSogCoverage(const Actor& a, const std::vector<Eigen::VectorXd>& poses,
                               const std::vector<Camera>& cameras) {
  SogCoverage out;
  for (const Eigen::VectorXd& q : poses) {
    const SkeletonState st = a.skeleton.ForwardKinematics(q);
    PosedMesh posed;
    a.PoseMesh(st, &posed);
    for (const Camera& cam : cameras) {
      RenderTarget t;
      t.Reset(cam.width, cam.height, false, true);
      RenderMesh(cam, a.View(posed), Lighting{}, &t);
      const cv::Mat silhouette = t.labels > 0;
      std::vector<Gaussian2d> g2;
      ProjectSog(a.sog, st, cam, &g2);
      const cv::Mat cover = SogCoverageMask(g2, cam.width, cam.height);
      cv::Mat both, spill;
      cv::bitwise_and(silhouette, cover, both);
      cv::bitwise_and(cover, ~silhouette, spill);
      const int sil = cv::countNonZero(silhouette), cov = cv::countNonZero(cover);
      if (sil > 0)
        out.worst_coverage =
            std::min(out.worst_coverage, static_cast<double>(cv::countNonZero(both)) / sil);
      if (cov > 0)
        out.worst_spill =
            std::max(out.worst_spill, static_cast<double>(cv::countNonZero(spill)) / cov);
    }
  }
  return out;
}

namespace {

void WriteWeights(const SkinWeights& w, const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write skin weights", path.string()));
  out << "# stagecap skin weights: one line per vertex, pairs of (joint index, weight)\n";
  for (int v = 0; v < w.num_vertices(); ++v) {
    for (int k = 0; k < kMaxInfluences && w.joint[v][k] >= 0; ++k) {
      out << (k ? " " : "") << w.joint[v][k] << " " << fmt::format("{:.5f}", w.weight[v][k]);
    }
    out << "\n";
  }
  if (!out) throw std::runtime_error(fmt::format("{}: write failed", path.string()));
}

SkinWeights ReadWeights(const std::filesystem::path& path, int num_vertices, int num_joints) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open skin weights", path.string()));
  SkinWeights w;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::array<int, kMaxInfluences> j;
    std::array<float, kMaxInfluences> x;
    j.fill(-1);
    x.fill(0);
    int k = 0, joint;
    float weight;
    while (ls >> joint >> weight) {
      if (k >= kMaxInfluences || joint < 0 || joint >= num_joints || !(weight >= 0)) {
        throw std::runtime_error(fmt::format("{}:{}: bad influence", path.string(), line_number));
      }
      j[k] = joint;
      x[k++] = weight;
    }
    if (k == 0)
      throw std::runtime_error(
          fmt::format("{}:{}: vertex without influences", path.string(), line_number));
    w.joint.push_back(j);
    w.weight.push_back(x);
  }
  if (w.num_vertices() != num_vertices) {
    throw std::runtime_error(fmt::format("{}: {} weight lines for a mesh of {} vertices",
                                         path.string(), w.num_vertices(), num_vertices));
  }
  return w;
}

YAML::Node Vec3Node(const Eigen::Vector3d& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  n.SetStyle(YAML::EmitterStyle::Flow);
  for (int k = 0; k < 3; ++k) n.push_back(v(k));
  return n;
}

Eigen::Vector3d ReadVec3(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsSequence() || n.size() != 3)
    throw std::runtime_error(where + ": expected [x, y, z]");
  return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()};
}

}  // namespace

void SaveActor(const Actor& a, const std::filesystem::path& path) {
  const std::string stem = path.stem().string();
  if (!path.parent_path().empty()) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec)
      throw std::runtime_error(
          fmt::format("{}: cannot create folder: {}", path.parent_path().string(), ec.message()));
  }
  const std::filesystem::path dir =
      path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "stagecap_actor" << YAML::Value << 1;
  out << YAML::Key << "name" << YAML::Value << a.name;
  out << YAML::Key << "skeleton" << YAML::Value << YAML::Load(a.skeleton.ToYaml());
  out << YAML::Key << "materials" << YAML::Value << YAML::BeginSeq;
  for (const Material& m : a.materials) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "label" << YAML::Value
        << static_cast<int>(m.label) << YAML::Key << "name" << YAML::Value << m.name << YAML::Key
        << "color" << YAML::Value << Vec3Node(m.color_rgb) << YAML::Key << "pattern" << YAML::Value
        << m.pattern << YAML::Key << "period_m" << YAML::Value << m.period_m << YAML::Key
        << "contrast" << YAML::Value << m.contrast << YAML::Key << "seed" << YAML::Value << m.seed
        << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "mesh" << YAML::Value << stem + "_mesh.obj";
  out << YAML::Key << "weights" << YAML::Value << stem + "_weights.txt";
  if (a.low_res_mesh.num_vertices() > 0) {
    out << YAML::Key << "low_res_mesh" << YAML::Value << stem + "_lowres_mesh.obj";
    out << YAML::Key << "low_res_weights" << YAML::Value << stem + "_lowres_weights.txt";
  }
  out << YAML::Key << "gaussians" << YAML::Value << YAML::BeginSeq;
  for (const SogGaussian& g : a.sog.gaussians) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "joint" << YAML::Value
        << a.skeleton.joint(g.joint).name << YAML::Key << "offset_m" << YAML::Value
        << Vec3Node(g.offset_m) << YAML::Key << "sigma_m" << YAML::Value << g.sigma_m << YAML::Key
        << "label" << YAML::Value << static_cast<int>(g.label) << YAML::Key << "color"
        << YAML::Value << Vec3Node(g.color_rgb) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  if (a.sog_refined) out << YAML::Key << "sog_refined" << YAML::Value << true;
  out << YAML::EndMap;
  std::ofstream f(path, std::ios::trunc);
  if (!f) throw std::runtime_error(fmt::format("{}: cannot write actor file", path.string()));
  f << "# stagecap actor (see libs/body/actor.h)\n" << out.c_str() << "\n";
  if (!f) throw std::runtime_error(fmt::format("{}: write failed", path.string()));
  WriteObj(a.mesh, dir / (stem + "_mesh.obj"));
  WriteWeights(a.weights, dir / (stem + "_weights.txt"));
  if (a.low_res_mesh.num_vertices() > 0) {
    WriteObj(a.low_res_mesh, dir / (stem + "_lowres_mesh.obj"));
    WriteWeights(a.low_res_weights, dir / (stem + "_lowres_weights.txt"));
  }
}

Actor LoadActor(const std::filesystem::path& path) {
  const std::string src = path.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(src);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(fmt::format("{}: cannot open actor file", src));
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}:{}: {}", src, e.mark.line + 1, e.msg));
  }
  if (!root["stagecap_actor"])
    throw std::runtime_error(
        fmt::format("{}: not a stagecap actor file (no stagecap_actor key)", src));
  const std::filesystem::path dir =
      path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  Actor a;
  try {
    static const std::set<std::string> kKeys = {
        "stagecap_actor", "name",         "skeleton",        "materials", "mesh",
        "weights",        "low_res_mesh", "low_res_weights", "gaussians", "sog_refined"};
    for (const auto& kv : root) {
      const std::string k = kv.first.as<std::string>();
      if (!kKeys.contains(k)) throw std::runtime_error(fmt::format("{}: unknown key '{}'", src, k));
    }
    a.name = root["name"] ? root["name"].as<std::string>() : path.stem().string();
    if (!root["skeleton"]) throw std::runtime_error(fmt::format("{}: skeleton: missing", src));
    YAML::Emitter sk;
    sk << root["skeleton"];
    a.skeleton = Skeleton::FromYaml(sk.c_str(), src + ": skeleton");
    for (size_t i = 0; root["materials"] && i < root["materials"].size(); ++i) {
      const YAML::Node& n = root["materials"][i];
      const std::string where = fmt::format("{}: materials[{}]", src, i);
      Material m;
      m.label = static_cast<std::uint8_t>(n["label"].as<int>());
      m.name = n["name"].as<std::string>();
      m.color_rgb = ReadVec3(n["color"], where + ".color");
      if (n["pattern"]) m.pattern = n["pattern"].as<std::string>();
      if (n["period_m"]) m.period_m = n["period_m"].as<double>();
      if (n["contrast"]) m.contrast = n["contrast"].as<double>();
      if (n["seed"]) m.seed = n["seed"].as<std::uint32_t>();
      a.materials.push_back(m);
    }
    if (!root["mesh"] || !root["weights"])
      throw std::runtime_error(fmt::format("{}: mesh and weights are required", src));
    a.mesh = ReadObj(dir / root["mesh"].as<std::string>()).mesh;
    a.weights = ReadWeights(dir / root["weights"].as<std::string>(), a.mesh.num_vertices(),
                            a.skeleton.num_joints());
    if (root["low_res_mesh"] && root["low_res_weights"]) {
      a.low_res_mesh = ReadObj(dir / root["low_res_mesh"].as<std::string>()).mesh;
      a.low_res_weights = ReadWeights(dir / root["low_res_weights"].as<std::string>(),
                                      a.low_res_mesh.num_vertices(), a.skeleton.num_joints());
    }
    for (size_t i = 0; root["gaussians"] && i < root["gaussians"].size(); ++i) {
      const YAML::Node& n = root["gaussians"][i];
      const std::string where = fmt::format("{}: gaussians[{}]", src, i);
      SogGaussian g;
      g.joint = a.skeleton.JointIndex(n["joint"].as<std::string>());
      if (g.joint < 0)
        throw std::runtime_error(where + ".joint: unknown joint '" + n["joint"].as<std::string>() +
                                 "'");
      g.offset_m = ReadVec3(n["offset_m"], where + ".offset_m");
      g.sigma_m = n["sigma_m"].as<double>();
      if (!(g.sigma_m > 0)) throw std::runtime_error(where + ".sigma_m: must be positive");
      g.label = static_cast<std::uint8_t>(n["label"].as<int>());
      if (n["color"]) g.color_rgb = ReadVec3(n["color"], where + ".color");
      a.sog.gaussians.push_back(g);
    }
    a.sog_refined = root["sog_refined"] && root["sog_refined"].as<bool>();
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}:{}: {}", src, e.mark.line + 1, e.msg));
  }
  a.GenerateTextures();
  return a;
}

}  // namespace stagecap
