#include "core/calibration_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <toml++/toml.h>
#include <yaml-cpp/yaml.h>

#include "core/logging.h"

namespace stagecap {
namespace {

std::string TypeName(const toml::node& node) {
  std::ostringstream os;
  os << node.type();
  return os.str();
}

// Error context: "<file>: [<table>].<field>".
struct FieldContext {
  const std::string& source;
  const std::string& table;
  [[noreturn]] void Fail(std::string_view field, const std::string& message) const {
    throw CalibrationError(fmt::format("{}: [{}].{}: {}", source, table, field, message));
  }
};

double NumberOrFail(const toml::node& node, const FieldContext& ctx, std::string_view field) {
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  ctx.Fail(field, fmt::format("expected a number, got {}", TypeName(node)));
}

const toml::node& RequireField(const toml::table& table, const FieldContext& ctx,
                               std::string_view field) {
  const toml::node* node = table.get(field);
  if (node == nullptr) ctx.Fail(field, "missing field");
  return *node;
}

std::vector<double> NumberArray(const toml::node& node, const FieldContext& ctx,
                                std::string_view field) {
  const toml::array* array = node.as_array();
  if (array == nullptr) {
    ctx.Fail(field, fmt::format("expected an array of numbers, got {}", TypeName(node)));
  }
  std::vector<double> values;
  for (size_t i = 0; i < array->size(); ++i) {
    values.push_back(NumberOrFail(*array->get(i), ctx, fmt::format("{}[{}]", field, i)));
  }
  return values;
}

std::vector<double> FixedArray(const toml::table& table, const FieldContext& ctx,
                               std::string_view field, size_t n) {
  std::vector<double> values = NumberArray(RequireField(table, ctx, field), ctx, field);
  if (values.size() != n) {
    ctx.Fail(field, fmt::format("expected {} numbers, got {}", n, values.size()));
  }
  return values;
}

int PixelCount(double value, const FieldContext& ctx, std::string_view field) {
  if (!(value >= 1.0) || value != std::floor(value) || value > 1e6) {
    ctx.Fail(field, fmt::format("expected a positive whole number of pixels, got {}", value));
  }
  return static_cast<int>(value);
}

Camera ParseCameraTable(const toml::table& table, const std::string& key,
                        const std::string& source) {
  const FieldContext ctx{source, key};
  Camera camera;

  static const std::set<std::string, std::less<>> kKnownKeys = {
      "name", "size", "matrix", "distortions", "rotation", "translation", "fisheye"};
  for (auto&& [k, v] : table) {
    if (!kKnownKeys.contains(k.str())) {
      GetLogger("core")->warn("{}: [{}].{}: unknown field ignored", source, key, k.str());
    }
  }

  if (const toml::node* name = table.get("name")) {
    const auto* s = name->as_string();
    if (s == nullptr) ctx.Fail("name", fmt::format("expected a string, got {}", TypeName(*name)));
    camera.name = s->get();
  } else {
    camera.name = key;
  }

  const std::vector<double> size = FixedArray(table, ctx, "size", 2);
  camera.width = PixelCount(size[0], ctx, "size[0]");
  camera.height = PixelCount(size[1], ctx, "size[1]");

  const toml::node& matrix_node = RequireField(table, ctx, "matrix");
  const toml::array* rows = matrix_node.as_array();
  if (rows == nullptr) {
    ctx.Fail("matrix",
             fmt::format("expected a 3x3 array of numbers, got {}", TypeName(matrix_node)));
  }
  if (rows->size() != 3) {
    ctx.Fail("matrix", fmt::format("expected 3 rows of 3 numbers, got {} rows", rows->size()));
  }
  Eigen::Matrix3d k;
  for (int r = 0; r < 3; ++r) {
    const std::string row_field = fmt::format("matrix[{}]", r);
    const std::vector<double> row = NumberArray(*rows->get(r), ctx, row_field);
    if (row.size() != 3) {
      ctx.Fail(row_field, fmt::format("expected 3 numbers, got {}", row.size()));
    }
    for (int c = 0; c < 3; ++c) k(r, c) = row[c];
  }
  if (k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || std::abs(k(2, 2) - 1.0) > 1e-12) {
    ctx.Fail("matrix", "expected an intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]");
  }
  if (k(0, 1) != 0) {
    ctx.Fail("matrix", fmt::format("non-zero skew {} is not supported", k(0, 1)));
  }
  k(2, 2) = 1.0;
  camera.SetK(k);

  bool fisheye = false;
  if (const toml::node* f = table.get("fisheye")) {
    const auto* b = f->as_boolean();
    if (b == nullptr)
      ctx.Fail("fisheye", fmt::format("expected true or false, got {}", TypeName(*f)));
    fisheye = b->get();
  }
  camera.model = fisheye ? CameraModel::kFisheye : CameraModel::kOpenCv;

  const std::vector<double> dist =
      NumberArray(RequireField(table, ctx, "distortions"), ctx, "distortions");
  if (fisheye) {
    if (dist.size() != 4) {
      ctx.Fail(
          "distortions",
          fmt::format("fisheye model expects 4 numbers [k1, k2, k3, k4], got {}", dist.size()));
    }
  } else if (dist.size() != 4 && dist.size() != 5) {
    ctx.Fail("distortions",
             fmt::format("expected 4 or 5 numbers [k1, k2, p1, p2(, k3)], got {}", dist.size()));
  }
  std::copy(dist.begin(), dist.end(), camera.distortion.begin());

  const std::vector<double> r = FixedArray(table, ctx, "rotation", 3);
  const std::vector<double> t = FixedArray(table, ctx, "translation", 3);
  camera.cam_from_world = Rigid3d::FromRodrigues({r[0], r[1], r[2]}, {t[0], t[1], t[2]});
  return camera;
}

// A table is a camera when it has a `matrix` key (Pose2Sim adds [metadata]).
bool LooksLikeCamera(const toml::table& table) { return table.contains("matrix"); }

std::string FormatDouble(double v) {
  if (v == 0.0) v = 0.0;                 // no "-0.0"
  std::string s = fmt::format("{}", v);  // shortest representation that round-trips
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string QuoteToml(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<int>(c));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

void ValidateCameras(const std::vector<Camera>& cameras, const std::string& source) {
  if (cameras.empty()) throw CalibrationError(fmt::format("{}: no camera found", source));
  std::set<std::string> names;
  for (const Camera& c : cameras) {
    const std::string& n = c.name;
    auto fail = [&](std::string_view field, const std::string& msg) {
      throw CalibrationError(fmt::format("{}: camera '{}': {}: {}", source, n, field, msg));
    };
    if (!names.insert(n).second) fail("name", "duplicate camera name");
    if (c.width <= 0 || c.height <= 0) fail("size", "width and height must be positive");
    if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy)) {
      fail("matrix",
           fmt::format("focal lengths must be positive and finite (fx={}, fy={})", c.fx, c.fy));
    }
    if (!std::isfinite(c.cx) || !std::isfinite(c.cy))
      fail("matrix", "principal point is not finite");
    for (double d : c.distortion) {
      if (!std::isfinite(d)) fail("distortions", "not finite");
    }
    if (!c.cam_from_world.translation.allFinite() ||
        !c.cam_from_world.rotation.coeffs().allFinite()) {
      fail("rotation/translation", "not finite");
    }
  }
}

std::vector<Camera> ParseCalibrationToml(std::string_view text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw CalibrationError(fmt::format("{}:{}:{}: TOML syntax error: {}", source,
                                       e.source().begin.line, e.source().begin.column,
                                       e.description()));
  }
  // Keep the cameras in file order (toml++ tables iterate by key).
  std::vector<std::pair<std::uint32_t, std::pair<std::string, const toml::table*>>> tables;
  for (auto&& [key, node] : root) {
    const toml::table* t = node.as_table();
    if (t != nullptr && LooksLikeCamera(*t)) {
      tables.push_back({node.source().begin.line, {std::string(key.str()), t}});
    }
  }
  std::stable_sort(tables.begin(), tables.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Camera> cameras;
  for (const auto& [line, entry] : tables) {
    cameras.push_back(ParseCameraTable(*entry.second, entry.first, source));
  }
  if (cameras.empty()) {
    throw CalibrationError(fmt::format(
        "{}: no camera table found (expected tables like [cam_01] with name, size, matrix, "
        "distortions, rotation, translation, fisheye)",
        source));
  }
  ValidateCameras(cameras, source);
  return cameras;
}

std::vector<Camera> ReadCalibrationToml(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CalibrationError(fmt::format("{}: cannot open calibration file", path.string()));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseCalibrationToml(buffer.str(), path.string());
}

std::string FormatCalibrationToml(const std::vector<Camera>& cameras) {
  std::string out;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const Camera& c = cameras[i];
    const bool fisheye = c.model == CameraModel::kFisheye;
    const size_t num_dist = fisheye ? 4 : (c.distortion[4] != 0.0 ? 5 : 4);
    std::vector<std::string> dist;
    for (size_t d = 0; d < num_dist; ++d) dist.push_back(FormatDouble(c.distortion[d]));
    const Eigen::Vector3d r = c.cam_from_world.RotationRodrigues();
    const Eigen::Vector3d& t = c.cam_from_world.translation;
    out += fmt::format("[cam_{:02d}]\n", i + 1);
    out += fmt::format("name = {}\n", QuoteToml(c.name));
    out += fmt::format("size = [ {}, {} ]\n", c.width, c.height);
    out +=
        fmt::format("matrix = [ [ {}, 0.0, {} ], [ 0.0, {}, {} ], [ 0.0, 0.0, 1.0 ] ]\n",
                    FormatDouble(c.fx), FormatDouble(c.cx), FormatDouble(c.fy), FormatDouble(c.cy));
    out += fmt::format("distortions = [ {} ]\n", fmt::join(dist, ", "));
    out += fmt::format("rotation = [ {}, {}, {} ]\n", FormatDouble(r.x()), FormatDouble(r.y()),
                       FormatDouble(r.z()));
    out += fmt::format("translation = [ {}, {}, {} ]\n", FormatDouble(t.x()), FormatDouble(t.y()),
                       FormatDouble(t.z()));
    out += fmt::format("fisheye = {}\n\n", fisheye ? "true" : "false");
  }
  out += "[metadata]\nadjusted = false\nerror = 0.0\n";
  return out;
}

void WriteCalibrationToml(const std::vector<Camera>& cameras, const std::filesystem::path& path) {
  ValidateCameras(cameras, path.string());
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw CalibrationError(fmt::format("{}: cannot write calibration file", path.string()));
    out << FormatCalibrationToml(cameras);
    out.flush();
    if (!out) throw CalibrationError(fmt::format("{}: write failed", tmp.string()));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);  // atomic: readers never see half a file
  if (ec) {
    throw CalibrationError(
        fmt::format("{}: cannot rename from {}: {}", path.string(), tmp.string(), ec.message()));
  }
}

// ---------------------------------------------------------------------------
// OpenCV FileStorage import.
namespace {

struct CvContext {
  std::string source;
  [[noreturn]] void Fail(std::string_view field, const std::string& message) const {
    throw CalibrationError(fmt::format("{}: {}: {}", source, field, message));
  }
};

cv::FileNode FirstOf(const cv::FileStorage& fs, std::initializer_list<const char*> names,
                     std::string* found) {
  for (const char* name : names) {
    cv::FileNode node = fs[name];
    if (!node.empty()) {
      *found = name;
      return node;
    }
  }
  return {};
}

cv::Mat ReadMat(const cv::FileNode& node, const CvContext& ctx, const std::string& field) {
  cv::Mat m;
  try {
    if (node.isSeq()) {
      std::vector<double> v;
      node >> v;
      m = cv::Mat(v, true);
    } else {
      // OpenCV allocates rows x cols before reading the data: a calibration
      // matrix is small, so the sizes are checked first.
      if (node.isMap()) {
        const cv::FileNode rows = node["rows"], cols = node["cols"], data = node["data"];
        if (!rows.isInt() || !cols.isInt() || !data.isSeq())
          ctx.Fail(field, "expected rows, cols and data (!!opencv-matrix)");
        const int r = static_cast<int>(rows), c = static_cast<int>(cols);
        if (r <= 0 || c <= 0 || r > 64 || c > 64 || static_cast<size_t>(r) * c != data.size())
          ctx.Fail(field, fmt::format("a {} x {} matrix with {} values", r, c, data.size()));
      }
      node >> m;
    }
  } catch (const cv::Exception& e) {
    ctx.Fail(field, fmt::format("cannot read as a matrix: {}", e.err));
  }
  if (m.empty()) ctx.Fail(field, "expected a matrix (!!opencv-matrix) or a sequence of numbers");
  m.convertTo(m, CV_64F);
  return m;
}

Eigen::Matrix3d ReadK(const cv::FileNode& node, const CvContext& ctx, const std::string& field) {
  cv::Mat m = ReadMat(node, ctx, field);
  if (m.rows * m.cols != 9) ctx.Fail(field, fmt::format("expected 3x3, got {}x{}", m.rows, m.cols));
  m = m.reshape(1, 3);
  Eigen::Matrix3d k;
  cv::cv2eigen(m, k);
  if (k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || std::abs(k(2, 2) - 1.0) > 1e-12) {
    ctx.Fail(field, "expected an intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]");
  }
  if (k(0, 1) != 0) ctx.Fail(field, fmt::format("non-zero skew {} is not supported", k(0, 1)));
  k(2, 2) = 1.0;
  return k;
}

std::array<double, 5> ReadDistortion(const cv::FileNode& node, const CvContext& ctx,
                                     const std::string& field) {
  std::array<double, 5> dist{};
  if (node.empty()) return dist;
  cv::Mat m = ReadMat(node, ctx, field);
  const int n = static_cast<int>(m.total());
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    ctx.Fail(field, fmt::format("expected 4, 5, 8, 12 or 14 coefficients, got {}", n));
  }
  const double* d = m.ptr<double>();
  for (int i = 0; i < n; ++i) {
    if (i < 5) {
      dist[i] = d[i];
    } else if (d[i] != 0.0) {
      ctx.Fail(field, fmt::format("coefficient {} is {}: only k1, k2, p1, p2, k3 are supported "
                                  "(rational, thin-prism and tilt models are not)",
                                  i, d[i]));
    }
  }
  return dist;
}

Eigen::Matrix3d ReadRotation(const cv::FileNode& node, const CvContext& ctx,
                             const std::string& field) {
  cv::Mat m = ReadMat(node, ctx, field);
  if (m.total() == 3) {
    return RotationFromRodrigues({m.at<double>(0), m.at<double>(1), m.at<double>(2)});
  }
  if (m.total() != 9) ctx.Fail(field, "expected a Rodrigues vector (3) or a rotation matrix (3x3)");
  m = m.reshape(1, 3);
  Eigen::Matrix3d r;
  cv::cv2eigen(m, r);
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-6 || r.determinant() < 0) {
    ctx.Fail(field, "not a rotation matrix (R^T R != I or det R < 0)");
  }
  return r;
}

Eigen::Vector3d ReadVector3(const cv::FileNode& node, const CvContext& ctx,
                            const std::string& field) {
  cv::Mat m = ReadMat(node, ctx, field);
  if (m.total() != 3) ctx.Fail(field, fmt::format("expected 3 numbers, got {}", m.total()));
  return {m.at<double>(0), m.at<double>(1), m.at<double>(2)};
}

// An image dimension: a whole number of pixels in [1, 1e6].
int Pixels(double v, const CvContext& ctx, const std::string& field) {
  if (!(v >= 1 && v <= 1e6) || v != std::floor(v))
    ctx.Fail(field, fmt::format("expected a whole number of pixels, got {}", v));
  return static_cast<int>(v);
}

std::optional<Eigen::Vector2i> ReadSize(const cv::FileStorage& fs, const CvContext& ctx) {
  if (!fs["image_width"].empty() && !fs["image_height"].empty()) {
    if (!fs["image_width"].isReal() && !fs["image_width"].isInt())
      ctx.Fail("image_width", "expected a number");
    if (!fs["image_height"].isReal() && !fs["image_height"].isInt())
      ctx.Fail("image_height", "expected a number");
    return Eigen::Vector2i(Pixels(fs["image_width"].real(), ctx, "image_width"),
                           Pixels(fs["image_height"].real(), ctx, "image_height"));
  }
  std::string field;
  cv::FileNode node = FirstOf(fs, {"image_size", "imageSize"}, &field);
  if (!node.empty()) {
    cv::Mat m = ReadMat(node, ctx, field);
    if (m.total() != 2) ctx.Fail(field, "expected [width, height]");
    return Eigen::Vector2i(Pixels(m.at<double>(0), ctx, field), Pixels(m.at<double>(1), ctx, field));
  }
  return std::nullopt;
}

}  // namespace

static std::vector<Camera> ReadOpenCvCalibrationUnchecked(const std::filesystem::path& path,
                                                          std::optional<Eigen::Vector2i> fallback_size);

std::vector<Camera> ReadOpenCvCalibration(const std::filesystem::path& path,
                                          std::optional<Eigen::Vector2i> fallback_size) {
  // OpenCV's FileNode accessors throw cv::Exception (an assertion text) on a
  // node of the wrong kind: they become one error naming the file.
  try {
    return ReadOpenCvCalibrationUnchecked(path, fallback_size);
  } catch (const CalibrationError&) {
    throw;
  } catch (const cv::Exception& e) {
    throw CalibrationError(
        fmt::format("{}: not a calibration this reader understands: {}", path.string(), e.err));
  } catch (const std::exception& e) {  // e.g. std::length_error from the parser
    throw CalibrationError(fmt::format("{}: cannot parse: {}", path.string(), e.what()));
  }
}

static std::vector<Camera> ReadOpenCvCalibrationUnchecked(const std::filesystem::path& path,
                                                          std::optional<Eigen::Vector2i> fallback_size) {
  const CvContext ctx{path.string()};
  if (!std::filesystem::exists(path)) ctx.Fail("file", "does not exist");
  {
    // FileStorage's text formats hold no NUL byte, and OpenCV 4.6's YAML
    // parser can spin forever on one (found by fuzzing): refused first.
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (const auto nul = bytes.find('\0'); nul != std::string::npos)
      ctx.Fail("file", fmt::format("binary data (a NUL byte at offset {}): not a YAML, XML or JSON "
                                   "calibration", nul));
    // The same parser also spins on some malformed YAML (found by fuzzing):
    // the text must be YAML (yaml-cpp, OpenCV's "%YAML:1.0" line aside) or
    // JSON (nlohmann) before OpenCV reads it. XML goes to OpenCV as it is.
    const size_t first = bytes.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && bytes[first] == '{') {
      try {
        (void)nlohmann::json::parse(bytes);
      } catch (const nlohmann::json::exception& e) {
        ctx.Fail("file", fmt::format("invalid JSON: {}", e.what()));
      }
    } else if (first == std::string::npos || bytes.compare(first, 5, "<?xml") != 0) {
      std::string yaml = bytes;
      if (yaml.rfind("%YAML:", 0) == 0) yaml[0] = '#';  // OpenCV's directive is not YAML's
      try {
        (void)YAML::Load(yaml);
      } catch (const YAML::Exception& e) {
        ctx.Fail("file", fmt::format("invalid YAML at line {}: {}", e.mark.line + 1, e.msg));
      }
    }
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(path.string(), cv::FileStorage::READ)) ctx.Fail("file", "cannot open");
  } catch (const cv::Exception& e) {
    ctx.Fail("file", fmt::format("not an OpenCV FileStorage file: {}", e.what()));
  }
  std::optional<Eigen::Vector2i> size = ReadSize(fs, ctx);
  if (!size) size = fallback_size;
  if (!size) {
    ctx.Fail("image_width/image_height",
             "missing image size (add image_width and image_height, or pass the size)");
  }

  std::vector<Camera> cameras;
  auto make = [&](const std::string& name, const Eigen::Matrix3d& k,
                  const std::array<double, 5>& dist, const Rigid3d& cam_from_world) {
    Camera c;
    c.name = name;
    c.width = size->x();
    c.height = size->y();
    c.SetK(k);
    c.distortion = dist;
    c.cam_from_world = cam_from_world;
    cameras.push_back(c);
  };

  std::string k_field;
  cv::FileNode k_node = FirstOf(fs, {"camera_matrix", "cameraMatrix", "K"}, &k_field);
  if (!k_node.empty()) {
    std::string d_field = "distortion_coefficients";
    cv::FileNode d_node =
        FirstOf(fs, {"distortion_coefficients", "dist_coeffs", "distCoeffs", "D"}, &d_field);
    Rigid3d cam_from_world;
    std::string r_field, t_field;
    cv::FileNode r_node = FirstOf(fs, {"rvec", "R"}, &r_field);
    cv::FileNode t_node = FirstOf(fs, {"tvec", "T"}, &t_field);
    if (!r_node.empty() != !t_node.empty()) {
      ctx.Fail(r_node.empty() ? "rvec/R" : "tvec/T",
               "extrinsics need both rotation and translation");
    }
    if (!r_node.empty()) {
      cam_from_world =
          Rigid3d(ReadRotation(r_node, ctx, r_field), ReadVector3(t_node, ctx, t_field));
    }
    make(path.stem().string(), ReadK(k_node, ctx, k_field), ReadDistortion(d_node, ctx, d_field),
         cam_from_world);
  } else if (!fs["M1"].empty()) {
    if (fs["M2"].empty()) ctx.Fail("M2", "stereo calibration has M1 but no M2");
    make("cam_1", ReadK(fs["M1"], ctx, "M1"), ReadDistortion(fs["D1"], ctx, "D1"), Rigid3d());
    Rigid3d cam2_from_cam1;
    if (!fs["R"].empty() && !fs["T"].empty()) {
      cam2_from_cam1 = Rigid3d(ReadRotation(fs["R"], ctx, "R"), ReadVector3(fs["T"], ctx, "T"));
    } else {
      GetLogger("core")->warn("{}: stereo file without R and T: both cameras at the origin",
                              path.string());
    }
    make("cam_2", ReadK(fs["M2"], ctx, "M2"), ReadDistortion(fs["D2"], ctx, "D2"), cam2_from_cam1);
  } else {
    ctx.Fail("camera_matrix",
             "no camera matrix found (expected camera_matrix, cameraMatrix, K, "
             "or stereo M1/M2)");
  }
  ValidateCameras(cameras, path.string());
  return cameras;
}

std::vector<Camera> ReadCalibration(const std::filesystem::path& path,
                                    std::optional<Eigen::Vector2i> fallback_size) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".toml") return ReadCalibrationToml(path);
  if (ext == ".yml" || ext == ".yaml" || ext == ".xml" || ext == ".json") {
    return ReadOpenCvCalibration(path, fallback_size);
  }
  throw CalibrationError(fmt::format(
      "{}: unknown calibration format '{}' (expected .toml, or OpenCV .yml/.yaml/.xml/.json)",
      path.string(), ext));
}

}  // namespace stagecap
