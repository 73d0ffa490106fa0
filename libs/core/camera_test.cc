#include "core/camera.h"

#include <random>

#include <catch2/catch.hpp>
#include <opencv2/calib3d.hpp>

#include "core/camera_ring.h"
#include "core/random.h"

namespace stagecap {
namespace {

struct RandomScene {
  Camera camera;
  Eigen::Vector3d rvec, tvec;
  std::vector<Eigen::Vector3d> points_world;
};

// A random camera with strong but monotonic distortion and points in front of
// it spread over (and a little beyond) its field of view.
RandomScene MakeRandomScene(std::mt19937_64& rng, CameraModel model, int num_points) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RandomScene s;
  Camera& c = s.camera;
  c.name = "random";
  c.width = 1280;
  c.height = 960;
  c.fx = 800 + 600 * u(rng);
  c.fy = c.fx * (1.0 + 0.02 * u(rng));
  c.cx = 640 + 40 * u(rng);
  c.cy = 480 + 40 * u(rng);
  c.model = model;
  if (model == CameraModel::kOpenCv) {
    c.distortion = {0.25 * u(rng), 0.08 * u(rng), 0.005 * u(rng), 0.005 * u(rng), 0.02 * u(rng)};
  } else {
    c.distortion = {0.1 * u(rng), 0.03 * u(rng), 0.01 * u(rng), 0.005 * u(rng), 0.0};
  }
  s.rvec = DrawVector<3>(u, rng) * 2.0;
  s.tvec = DrawVector<3>(u, rng) + Eigen::Vector3d(0, 0, 3.0);
  c.cam_from_world = Rigid3d::FromRodrigues(s.rvec, s.tvec);
  const Rigid3d world_from_cam = c.cam_from_world.Inverse();
  for (int i = 0; i < num_points; ++i) {
    const double z = 0.5 + 9.5 * (0.5 + 0.5 * u(rng));
    const Eigen::Vector2d xy = DrawVector<2>(u, rng);
    const Eigen::Vector3d p_cam(0.7 * z * xy.x(), 0.55 * z * xy.y(), z);
    s.points_world.push_back(world_from_cam * p_cam);
  }
  return s;
}

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

TEST_CASE("projection equals cv::projectPoints to 1e-9 px (10,000 points, 100 cameras)") {
  std::mt19937_64 rng(42);
  double max_err = 0;
  int count = 0;
  for (int cam = 0; cam < 100; ++cam) {
    const RandomScene s = MakeRandomScene(rng, CameraModel::kOpenCv, 100);
    std::vector<cv::Point3d> obj;
    for (const auto& p : s.points_world) obj.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> ref;
    const std::vector<double> dist(s.camera.distortion.begin(), s.camera.distortion.end());
    cv::projectPoints(obj, std::vector<double>{s.rvec.x(), s.rvec.y(), s.rvec.z()},
                      std::vector<double>{s.tvec.x(), s.tvec.y(), s.tvec.z()}, ToCv(s.camera.K()),
                      dist, ref);
    for (size_t i = 0; i < obj.size(); ++i) {
      const auto uv = s.camera.Project(s.points_world[i]);
      REQUIRE(uv.has_value());
      max_err = std::max(max_err, (*uv - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
      ++count;
    }
  }
  INFO("max |ours - OpenCV| = " << max_err << " px over " << count << " points");
  CHECK(count == 10000);
  CHECK(max_err < 1e-9);
}

TEST_CASE("fisheye projection equals cv::fisheye::projectPoints to 1e-9 px") {
  std::mt19937_64 rng(43);
  double max_err = 0;
  for (int cam = 0; cam < 20; ++cam) {
    const RandomScene s = MakeRandomScene(rng, CameraModel::kFisheye, 100);
    std::vector<cv::Point3d> obj;
    for (const auto& p : s.points_world) obj.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> ref;
    cv::fisheye::projectPoints(obj, ref, cv::Vec3d(s.rvec.x(), s.rvec.y(), s.rvec.z()),
                               cv::Vec3d(s.tvec.x(), s.tvec.y(), s.tvec.z()), ToCv(s.camera.K()),
                               cv::Vec4d(s.camera.distortion[0], s.camera.distortion[1],
                                         s.camera.distortion[2], s.camera.distortion[3]));
    for (size_t i = 0; i < obj.size(); ++i) {
      const Eigen::Vector2d uv = *s.camera.Project(s.points_world[i]);
      max_err = std::max(max_err, (uv - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
    }
  }
  INFO("max fisheye error " << max_err << " px");
  CHECK(max_err < 1e-9);
}

TEST_CASE("projection Jacobian equals central differences to 1e-6 relative") {
  std::mt19937_64 rng(44);
  for (CameraModel model : {CameraModel::kOpenCv, CameraModel::kFisheye}) {
    double worst = 0;
    for (int cam = 0; cam < 50; ++cam) {
      const RandomScene s = MakeRandomScene(rng, model, 40);
      for (const Eigen::Vector3d& p : s.points_world) {
        Eigen::Vector2d uv;
        Eigen::Matrix<double, 2, 3> J;
        REQUIRE(s.camera.ProjectWithJacobian(p, &uv, &J));
        CHECK((uv - *s.camera.Project(p)).norm() == 0.0);
        Eigen::Matrix<double, 2, 3> J_fd;
        const double h = 1e-5;
        for (int k = 0; k < 3; ++k) {
          Eigen::Vector3d dp = Eigen::Vector3d::Zero();
          dp(k) = h;
          J_fd.col(k) = (*s.camera.Project(p + dp) - *s.camera.Project(p - dp)) / (2 * h);
        }
        worst = std::max(worst, (J - J_fd).norm() / J.norm());
      }
    }
    INFO("model " << static_cast<int>(model) << ": worst relative Jacobian error " << worst);
    CHECK(worst < 1e-6);
  }
}

TEST_CASE("undistortion inverts distortion and agrees with cv::undistortPoints") {
  std::mt19937_64 rng(45);
  for (CameraModel model : {CameraModel::kOpenCv, CameraModel::kFisheye}) {
    double worst_inverse = 0, worst_cv = 0;
    for (int cam = 0; cam < 50; ++cam) {
      const RandomScene s = MakeRandomScene(rng, model, 50);
      std::vector<cv::Point2d> pixels;
      std::vector<Eigen::Vector2d> truth;
      for (const Eigen::Vector3d& p : s.points_world) {
        const Eigen::Vector3d p_cam = s.camera.cam_from_world * p;
        truth.emplace_back(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
        const Eigen::Vector2d uv = s.camera.ImageFromCam(p_cam);
        pixels.emplace_back(uv.x(), uv.y());
        worst_inverse =
            std::max(worst_inverse, (s.camera.NormalizedFromImage(uv) - truth.back()).norm());
      }
      std::vector<cv::Point2d> ref;
      if (model == CameraModel::kOpenCv) {
        const std::vector<double> dist(s.camera.distortion.begin(), s.camera.distortion.end());
        cv::undistortPoints(
            pixels, ref, ToCv(s.camera.K()), dist, cv::noArray(), cv::noArray(),
            cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
      } else {
        cv::fisheye::undistortPoints(
            pixels, ref, ToCv(s.camera.K()),
            cv::Vec4d(s.camera.distortion[0], s.camera.distortion[1], s.camera.distortion[2],
                      s.camera.distortion[3]),
            cv::noArray(), cv::noArray(),
            cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
      }
      for (size_t i = 0; i < ref.size(); ++i) {
        const Eigen::Vector2d ours = s.camera.NormalizedFromImage({pixels[i].x, pixels[i].y});
        worst_cv = std::max(worst_cv, (ours - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
      }
    }
    INFO("model " << static_cast<int>(model) << ": inverse " << worst_inverse << ", vs OpenCV "
                  << worst_cv);
    CHECK(worst_inverse < 1e-10);
    CHECK(worst_cv < 1e-6);
  }
}

TEST_CASE("a ray cast through a projected pixel passes through the point") {
  std::mt19937_64 rng(46);
  const RandomScene s = MakeRandomScene(rng, CameraModel::kOpenCv, 500);
  for (const Eigen::Vector3d& p : s.points_world) {
    const Ray3d ray = s.camera.CastRay(*s.camera.Project(p));
    CHECK(ray.direction_world.norm() == Approx(1.0).epsilon(1e-12));
    CHECK((ray.origin_world - s.camera.CenterWorld()).norm() < 1e-12);
    const Eigen::Vector3d d = p - ray.origin_world;
    CHECK(d.dot(ray.direction_world) > 0);
    CHECK((d - d.dot(ray.direction_world) * ray.direction_world).norm() < 1e-9);
  }
}

TEST_CASE("points behind the camera do not project") {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  CHECK_FALSE(c.Project({0, 0, -1}).has_value());
  CHECK_FALSE(c.Project({0, 0, 0}).has_value());
  Eigen::Vector2d uv(7, 7);
  Eigen::Matrix<double, 2, 3> J;
  CHECK_FALSE(c.ProjectWithJacobian({0.1, 0, -2}, &uv, &J));
  CHECK(uv == Eigen::Vector2d(7, 7));
  REQUIRE(c.Project({0, 0, 2}).has_value());
  CHECK((*c.Project({0, 0, 2}) - Eigen::Vector2d(320, 240)).norm() == 0);
  CHECK((*c.Project({1, 0.5, 2}) - Eigen::Vector2d(570, 365)).norm() < 1e-12);
}

TEST_CASE("camera ring: cameras look at the target with world z up in the image") {
  CameraRingOptions o;
  o.num_cameras = 6;
  o.radius_m = 4.0;
  o.height_m = 2.0;
  const auto cams = MakeCameraRing(o);
  REQUIRE(cams.size() == 6);
  CHECK(cams[0].name == "cam_01");
  CHECK(cams[5].name == "cam_06");
  for (const Camera& c : cams) {
    const Eigen::Vector2d target = *c.Project(o.look_at_world);
    CHECK((target - Eigen::Vector2d(c.cx, c.cy)).norm() < 1e-9);
    const Eigen::Vector2d above = *c.Project(o.look_at_world + Eigen::Vector3d(0, 0, 0.5));
    CHECK(above.y() < target.y());  // image v grows downwards
    CHECK(std::abs(above.x() - target.x()) < 1e-9);
    const Eigen::Vector3d center = c.CenterWorld();
    CHECK(center.z() == Approx(2.0));
    CHECK(std::hypot(center.x(), center.y()) == Approx(4.0));
    // Horizontal FOV: a point at the image edge lies at hfov/2 from the axis.
    const Ray3d edge = c.CastRay({-0.5, c.cy});
    const Ray3d axis = c.CastRay({c.cx, c.cy});
    const double angle = std::acos(edge.direction_world.dot(axis.direction_world)) * 180 / M_PI;
    CHECK(angle == Approx(30.0).epsilon(1e-3));
  }
  CameraRingOptions bad;
  bad.radius_m = -1;
  CHECK_THROWS_WITH(MakeCameraRing(bad), Catch::Contains("radius_m"));
}

}  // namespace
}  // namespace stagecap
