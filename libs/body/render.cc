#include "body/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "core/check.h"

namespace stagecap {

Eigen::Vector3d Lighting::Irradiance(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  Eigen::Vector3d e = ambient_rgb;
  for (const Light& l : lights) {
    Eigen::Vector3d to_light;
    double scale = l.intensity;
    if (l.type == Light::Type::kDirectional) {
      to_light = -l.direction_world.normalized();
    } else {
      const Eigen::Vector3d d = l.position_world - p;
      const double dist = d.norm();
      if (dist < 1e-9) continue;
      to_light = d / dist;
      if (l.range_m > 0) scale /= 1.0 + (dist / l.range_m) * (dist / l.range_m);
      if (l.type == Light::Type::kSpot) {
        const double cos_angle = (-to_light).dot(l.direction_world.normalized());
        const double ci = std::cos(l.spot_inner_deg * M_PI / 180),
                     co = std::cos(l.spot_outer_deg * M_PI / 180);
        if (cos_angle <= co) continue;
        if (cos_angle < ci) {
          const double x = (cos_angle - co) / (ci - co);
          scale *= x * x * (3 - 2 * x);
        }
      }
    }
    const double lambert = n.dot(to_light);
    if (lambert > 0) e += scale * lambert * l.color_rgb;
  }
  return e;
}

void RenderTarget::Reset(int width, int height, bool with_color, bool with_labels,
                         const cv::Vec3f& background) {
  depth.create(height, width, CV_32F);
  depth.setTo(std::numeric_limits<float>::infinity());
  if (with_color) {
    color.create(height, width, CV_32FC3);
    color.setTo(background);
  } else {
    color.release();
  }
  if (with_labels) {
    labels.create(height, width, CV_8U);
    labels.setTo(0);
  } else {
    labels.release();
  }
}

namespace {

struct ClipVertex {
  Eigen::Vector3d p_cam;
  Eigen::Vector3d p_world;
  Eigen::Vector3d n_world;
  Eigen::Vector2d uv;
};

ClipVertex Lerp(const ClipVertex& a, const ClipVertex& b, double t) {
  return {a.p_cam + t * (b.p_cam - a.p_cam), a.p_world + t * (b.p_world - a.p_world),
          a.n_world + t * (b.n_world - a.n_world), a.uv + t * (b.uv - a.uv)};
}

cv::Vec3f SampleTexture(const cv::Mat& tex, double u_m, double v_m, double tile_m) {
  const double fu = u_m / tile_m * tex.cols, fv = v_m / tile_m * tex.rows;
  const double x = fu - std::floor(fu / tex.cols) * tex.cols;
  const double y = fv - std::floor(fv / tex.rows) * tex.rows;
  const int x0 = static_cast<int>(x) % tex.cols, y0 = static_cast<int>(y) % tex.rows;
  const int x1 = (x0 + 1) % tex.cols, y1 = (y0 + 1) % tex.rows;
  const float ax = static_cast<float>(x - std::floor(x)),
              ay = static_cast<float>(y - std::floor(y));
  const cv::Vec3f& c00 = tex.at<cv::Vec3f>(y0, x0);
  const cv::Vec3f& c01 = tex.at<cv::Vec3f>(y0, x1);
  const cv::Vec3f& c10 = tex.at<cv::Vec3f>(y1, x0);
  const cv::Vec3f& c11 = tex.at<cv::Vec3f>(y1, x1);
  return (c00 * (1 - ax) + c01 * ax) * (1 - ay) + (c10 * (1 - ax) + c11 * ax) * ay;
}

// Rasterises one camera-space triangle (all z >= near).
void RasterTriangle(const Camera& cam, const ClipVertex v[3], std::uint8_t label,
                    const MeshView& mesh, const Lighting& lighting, RenderTarget* t) {
  Eigen::Vector2d s[3];
  for (int k = 0; k < 3; ++k) s[k] = cam.ImageFromCam(v[k].p_cam);
  const double area = (s[1] - s[0]).x() * (s[2] - s[0]).y() - (s[1] - s[0]).y() * (s[2] - s[0]).x();
  if (std::abs(area) < 1e-12) return;
  if (!std::isfinite(area)) return;
  const int W = t->depth.cols, H = t->depth.rows;
  // The bounding box is clipped to the image in double before it becomes an
  // int: a vertex just beyond the near plane projects to ~1e12 px (UBSan).
  auto to_px = [](double v, int lo, int hi) {
    return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
  };
  const int x0 = to_px(std::ceil(std::min({s[0].x(), s[1].x(), s[2].x()})), 0, W);
  const int x1 = to_px(std::floor(std::max({s[0].x(), s[1].x(), s[2].x()})), -1, W - 1);
  const int y0 = to_px(std::ceil(std::min({s[0].y(), s[1].y(), s[2].y()})), 0, H);
  const int y1 = to_px(std::floor(std::max({s[0].y(), s[1].y(), s[2].y()})), -1, H - 1);
  if (x0 > x1 || y0 > y1) return;
  const double inv_z[3] = {1.0 / v[0].p_cam.z(), 1.0 / v[1].p_cam.z(), 1.0 / v[2].p_cam.z()};
  const bool want_color = !t->color.empty();
  const bool want_labels = !t->labels.empty();
  const std::uint8_t output_label =
      mesh.label_override >= 0 ? static_cast<std::uint8_t>(mesh.label_override) : label;
  const cv::Mat* texture = nullptr;
  if (want_color && mesh.textures != nullptr && label < mesh.textures->size() &&
      !(*mesh.textures)[label].empty()) {
    texture = &(*mesh.textures)[label];
  }
  Eigen::Vector3d flat(0.5, 0.5, 0.5);
  if (mesh.flat_color != nullptr && label < mesh.flat_color->size())
    flat = (*mesh.flat_color)[label];
  const double inv_area = 1.0 / area;
  for (int y = y0; y <= y1; ++y) {
    float* depth_row = t->depth.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d p(x, y);
      // Barycentrics in screen space (edge functions); top-left-ish fill rule
      // by accepting exact zeros once through >= 0 on all edges.
      double w0 = ((s[1] - p).x() * (s[2] - p).y() - (s[1] - p).y() * (s[2] - p).x()) * inv_area;
      double w1 = ((s[2] - p).x() * (s[0] - p).y() - (s[2] - p).y() * (s[0] - p).x()) * inv_area;
      double w2 = 1.0 - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      // Perspective-correct weights.
      const double q0 = w0 * inv_z[0], q1 = w1 * inv_z[1], q2 = w2 * inv_z[2];
      const double qs = q0 + q1 + q2;
      const float z = static_cast<float>(1.0 / qs);
      if (z >= depth_row[x]) continue;
      depth_row[x] = z;
      if (want_labels) t->labels.at<std::uint8_t>(y, x) = output_label;
      if (!want_color) continue;
      const double b0 = q0 / qs, b1 = q1 / qs, b2 = q2 / qs;
      Eigen::Vector3d albedo = flat;
      if (texture != nullptr) {
        const Eigen::Vector2d uv = b0 * v[0].uv + b1 * v[1].uv + b2 * v[2].uv;
        const cv::Vec3f c = SampleTexture(*texture, uv.x(), uv.y(), mesh.texture_tile_m);
        albedo = Eigen::Vector3d(c[0], c[1], c[2]);
      }
      const Eigen::Vector3d pw = b0 * v[0].p_world + b1 * v[1].p_world + b2 * v[2].p_world;
      Eigen::Vector3d n = b0 * v[0].n_world + b1 * v[1].n_world + b2 * v[2].n_world;
      const double nl = n.norm();
      n = nl > 0 ? Eigen::Vector3d(n / nl) : Eigen::Vector3d::UnitZ();
      if (!t->albedo.empty()) {  // G-buffer: store, shade later (ShadeGBuffer)
        t->albedo.at<cv::Vec3f>(y, x) = cv::Vec3f(albedo.x(), albedo.y(), albedo.z());
        t->position.at<cv::Vec3f>(y, x) = cv::Vec3f(pw.x(), pw.y(), pw.z());
        t->normal.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
        continue;
      }
      const Eigen::Vector3d e = lighting.Irradiance(pw, n);
      t->color.at<cv::Vec3f>(y, x) =
          cv::Vec3f(static_cast<float>(albedo.x() * e.x()), static_cast<float>(albedo.y() * e.y()),
                    static_cast<float>(albedo.z() * e.z()));
    }
  }
}

}  // namespace

void RenderMesh(const Camera& cam, const MeshView& mesh, const Lighting& lighting,
                RenderTarget* t) {
  STAGECAP_CHECK(mesh.vertices_world != nullptr && mesh.faces != nullptr);
  STAGECAP_CHECK(!t->depth.empty());
  const bool want_color = !t->color.empty();
  STAGECAP_CHECK(t->labels.empty() || mesh.face_label != nullptr);
  const Eigen::Matrix3Xd& V = *mesh.vertices_world;
  const int nv = static_cast<int>(V.cols());
  const Eigen::Matrix3d R = cam.cam_from_world.RotationMatrix();
  const Eigen::Vector3d T = cam.cam_from_world.translation;
  Eigen::Matrix3Xd p_cam = (R * V).colwise() + T;
  const double near = 0.01;
  const Eigen::Vector3d center = cam.CenterWorld();
  const bool have_n =
      want_color && mesh.normals_world != nullptr && mesh.normals_world->cols() == nv;
  const bool have_uv = want_color && mesh.uvs_m != nullptr && mesh.uvs_m->cols() == nv;
  const Eigen::Matrix3Xi& F = *mesh.faces;
  for (int f = 0; f < F.cols(); ++f) {
    const int i0 = F(0, f), i1 = F(1, f), i2 = F(2, f);
    const double z0 = p_cam(2, i0), z1 = p_cam(2, i1), z2 = p_cam(2, i2);
    if (z0 < near && z1 < near && z2 < near) continue;
    if (mesh.cull_back_faces) {
      const Eigen::Vector3d a = V.col(i0);
      const Eigen::Vector3d n = (V.col(i1) - a).cross(V.col(i2) - a);
      if (n.dot(center - a) <= 0) continue;
    }
    const std::uint8_t label = mesh.face_label != nullptr ? (*mesh.face_label)[f] : 0;
    ClipVertex cv[3];
    const int idx[3] = {i0, i1, i2};
    for (int k = 0; k < 3; ++k) {
      cv[k].p_cam = p_cam.col(idx[k]);
      cv[k].p_world = V.col(idx[k]);
      cv[k].n_world =
          have_n ? Eigen::Vector3d(mesh.normals_world->col(idx[k])) : Eigen::Vector3d::UnitZ();
      cv[k].uv = have_uv ? Eigen::Vector2d(mesh.uvs_m->col(idx[k])) : Eigen::Vector2d::Zero();
    }
    if (z0 >= near && z1 >= near && z2 >= near) {
      RasterTriangle(cam, cv, label, mesh, lighting, t);
      continue;
    }
    // Sutherland-Hodgman against z = near.
    std::vector<ClipVertex> poly;
    for (int k = 0; k < 3; ++k) {
      const ClipVertex& a = cv[k];
      const ClipVertex& b = cv[(k + 1) % 3];
      const bool ina = a.p_cam.z() >= near, inb = b.p_cam.z() >= near;
      if (ina) poly.push_back(a);
      if (ina != inb)
        poly.push_back(Lerp(a, b, (near - a.p_cam.z()) / (b.p_cam.z() - a.p_cam.z())));
    }
    for (size_t k = 1; k + 1 < poly.size(); ++k) {
      const ClipVertex tri[3] = {poly[0], poly[k], poly[k + 1]};
      RasterTriangle(cam, tri, label, mesh, lighting, t);
    }
  }
}

bool ProjectMeshVertices(const Camera& cam, const Eigen::Matrix3Xd& V, ProjectedVertices* out) {
  const int nv = static_cast<int>(V.cols());
  const Eigen::Matrix3d R = cam.cam_from_world.RotationMatrix();
  const Eigen::Vector3d T = cam.cam_from_world.translation;
  const double near = 0.01;                              // as RenderMesh
  const Eigen::Matrix3Xd p_cam = (R * V).colwise() + T;  // as RenderMesh
  out->uv.resize(nv);
  out->inv_z.resize(nv);
  for (int i = 0; i < nv; ++i) {
    if (p_cam(2, i) < near) return false;
    out->uv[i] = cam.ImageFromCam(p_cam.col(i));
    out->inv_z[i] = 1.0 / p_cam(2, i);
  }
  return true;
}

namespace {

// std::ceil / std::floor of v as an int, for |v| < 2^31 (the same integer).
int CeilToInt(double v) {
  const int i = static_cast<int>(v);  // toward zero
  return i + (static_cast<double>(i) < v);
}
int FloorToInt(double v) {
  const int i = static_cast<int>(v);
  return i - (static_cast<double>(i) > v);
}

}  // namespace

void RasterizeMeshLabels(const Camera& cam, const MeshView& mesh, const ProjectedVertices& pv,
                         cv::Point origin, RenderTarget* t) {
  STAGECAP_CHECK(mesh.vertices_world != nullptr && mesh.faces != nullptr &&
                 mesh.face_label != nullptr);
  STAGECAP_CHECK(!t->depth.empty() && !t->labels.empty() && t->color.empty());
  const Eigen::Matrix3Xd& V = *mesh.vertices_world;
  STAGECAP_CHECK(static_cast<int>(pv.uv.size()) == V.cols());
  const std::vector<Eigen::Vector2d>& uv = pv.uv;
  const std::vector<double>& inv_z = pv.inv_z;
  const Eigen::Vector3d center = cam.CenterWorld();
  const Eigen::Matrix3Xi& F = *mesh.faces;
  // The window's pixels, in image coordinates: [ox, ox1] x [oy, oy1].
  const int ox = origin.x, oy = origin.y;
  const int ox1 = ox + t->depth.cols - 1, oy1 = oy + t->depth.rows - 1;
  for (int f = 0; f < F.cols(); ++f) {
    const int idx[3] = {F(0, f), F(1, f), F(2, f)};
    if (mesh.cull_back_faces) {
      const Eigen::Vector3d a = V.col(idx[0]);
      const Eigen::Vector3d n = (V.col(idx[1]) - a).cross(V.col(idx[2]) - a);
      if (n.dot(center - a) <= 0) continue;
    }
    const std::uint8_t label = mesh.label_override >= 0
                                   ? static_cast<std::uint8_t>(mesh.label_override)
                                   : (*mesh.face_label)[f];
    // RasterTriangle's coverage rule and depth, term for term.
    const Eigen::Vector2d s[3] = {uv[idx[0]], uv[idx[1]], uv[idx[2]]};
    const double area =
        (s[1] - s[0]).x() * (s[2] - s[0]).y() - (s[1] - s[0]).y() * (s[2] - s[0]).x();
    if (std::abs(area) < 1e-12) continue;
    // The box of pixel centres, max(ox, ceil(min x)) as ceil(max(ox, min x))
    // (the same integer), clamped in double first (far vertices), rounded by
    // integer conversion (baseline x86-64 has no rounding instruction).
    const int x0 = CeilToInt(std::clamp(std::min({s[0].x(), s[1].x(), s[2].x()}),
                                        static_cast<double>(ox), static_cast<double>(ox1 + 1)));
    const int x1 = FloorToInt(std::clamp(std::max({s[0].x(), s[1].x(), s[2].x()}),
                                         static_cast<double>(ox - 1), static_cast<double>(ox1)));
    const int y0 = CeilToInt(std::clamp(std::min({s[0].y(), s[1].y(), s[2].y()}),
                                        static_cast<double>(oy), static_cast<double>(oy1 + 1)));
    const int y1 = FloorToInt(std::clamp(std::max({s[0].y(), s[1].y(), s[2].y()}),
                                         static_cast<double>(oy - 1), static_cast<double>(oy1)));
    if (x0 > x1 || y0 > y1) continue;
    const double iz[3] = {inv_z[idx[0]], inv_z[idx[1]], inv_z[idx[2]]};
    const double inv_area = 1.0 / area;
    for (int y = y0; y <= y1; ++y) {
      float* depth_row = t->depth.ptr<float>(y - oy) - ox;
      std::uint8_t* label_row = t->labels.ptr<std::uint8_t>(y - oy) - ox;
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d p(x, y);
        const double w0 =
            ((s[1] - p).x() * (s[2] - p).y() - (s[1] - p).y() * (s[2] - p).x()) * inv_area;
        const double w1 =
            ((s[2] - p).x() * (s[0] - p).y() - (s[2] - p).y() * (s[0] - p).x()) * inv_area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = static_cast<float>(1.0 / (w0 * iz[0] + w1 * iz[1] + w2 * iz[2]));
        if (z >= depth_row[x]) continue;
        depth_row[x] = z;
        label_row[x] = label;
      }
    }
  }
}

void RenderTarget::EnableGBuffer() {
  STAGECAP_CHECK(!color.empty());
  albedo.create(color.size(), CV_32FC3);
  albedo.setTo(cv::Vec3f(0, 0, 0));
  position.create(color.size(), CV_32FC3);
  normal.create(color.size(), CV_32FC3);
  normal.setTo(cv::Vec3f(0, 0, 1));
}

void ShadeGBuffer(const RenderTarget& gbuffer, const Lighting& lighting, cv::Mat* color) {
  STAGECAP_CHECK(!gbuffer.albedo.empty());
  color->create(gbuffer.albedo.size(), CV_32FC3);
  // Per-light constants once per call.
  struct Prepared {
    const Light* light;
    Eigen::Vector3f to_light, position, direction, color;
    float cos_inner, cos_outer, inv_range2;
  };
  std::vector<Prepared> lights;
  for (const Light& l : lighting.lights) {
    if (l.intensity <= 0) continue;
    Prepared p;
    p.light = &l;
    p.to_light = (-l.direction_world.normalized()).cast<float>();
    p.position = l.position_world.cast<float>();
    p.direction = l.direction_world.normalized().cast<float>();
    p.color = (l.intensity * l.color_rgb).cast<float>();
    p.cos_inner = static_cast<float>(std::cos(l.spot_inner_deg * M_PI / 180));
    p.cos_outer = static_cast<float>(std::cos(l.spot_outer_deg * M_PI / 180));
    p.inv_range2 = l.range_m > 0 ? static_cast<float>(1.0 / (l.range_m * l.range_m)) : 0.f;
    lights.push_back(p);
  }
  const Eigen::Vector3f ambient = lighting.ambient_rgb.cast<float>();
  for (int y = 0; y < color->rows; ++y) {
    const cv::Vec3f* a = gbuffer.albedo.ptr<cv::Vec3f>(y);
    const cv::Vec3f* pos = gbuffer.position.ptr<cv::Vec3f>(y);
    const cv::Vec3f* nor = gbuffer.normal.ptr<cv::Vec3f>(y);
    cv::Vec3f* out = color->ptr<cv::Vec3f>(y);
    for (int x = 0; x < color->cols; ++x) {
      const Eigen::Vector3f p(pos[x][0], pos[x][1], pos[x][2]), n(nor[x][0], nor[x][1], nor[x][2]);
      Eigen::Vector3f e = ambient;
      for (const Prepared& l : lights) {
        Eigen::Vector3f to = l.to_light;
        float scale = 1.f;
        if (l.light->type != Light::Type::kDirectional) {
          const Eigen::Vector3f d = l.position - p;
          const float dist2 = d.squaredNorm();
          if (dist2 < 1e-12f) continue;
          to = d / std::sqrt(dist2);
          if (l.inv_range2 > 0) scale /= 1.f + dist2 * l.inv_range2;
          if (l.light->type == Light::Type::kSpot) {
            const float c = -to.dot(l.direction);
            if (c <= l.cos_outer) continue;
            if (c < l.cos_inner) {
              const float s = (c - l.cos_outer) / (l.cos_inner - l.cos_outer);
              scale *= s * s * (3 - 2 * s);
            }
          }
        }
        const float lambert = n.dot(to);
        if (lambert > 0) e += (scale * lambert) * l.color;
      }
      out[x] = cv::Vec3f(a[x][0] * e.x(), a[x][1] * e.y(), a[x][2] * e.z());
    }
  }
}

double SrgbToLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

const std::array<double, 256>& SrgbByteToLinearTable() {
  static const std::array<double, 256> kTable = [] {
    std::array<double, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = SrgbToLinear(i / 255.0);
    return t;
  }();
  return kTable;
}

cv::Mat ToSrgb8(const cv::Mat& linear) {
  cv::Mat out(linear.rows, linear.cols, CV_8UC3);
  for (int y = 0; y < linear.rows; ++y) {
    for (int x = 0; x < linear.cols; ++x) {
      const cv::Vec3f c = linear.at<cv::Vec3f>(y, x);
      cv::Vec3b o;
      for (int k = 0; k < 3; ++k) {
        const double l = std::clamp(static_cast<double>(c[k]), 0.0, 1.0);
        const double s = l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055;
        o[2 - k] = static_cast<std::uint8_t>(std::lround(255 * s));  // RGB -> BGR
      }
      out.at<cv::Vec3b>(y, x) = o;
    }
  }
  return out;
}

cv::Mat ColorizeLabels(const cv::Mat& labels) {
  static const cv::Vec3b kPalette[] = {{0, 0, 0},     {120, 160, 230}, {30, 60, 90},  {60, 60, 220},
                                       {200, 90, 40}, {220, 220, 220}, {0, 200, 200}, {200, 0, 200},
                                       {0, 160, 0},   {160, 160, 0}};
  cv::Mat out(labels.rows, labels.cols, CV_8UC3);
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x)
      out.at<cv::Vec3b>(y, x) = kPalette[labels.at<std::uint8_t>(y, x) % 10];
  return out;
}

}  // namespace stagecap
