#include "segmentation/appearance.h"

#include <Eigen/Dense>

namespace stagecap {

Eigen::VectorXd WeiszfeldMedian(const Eigen::MatrixXd& points, int max_iterations,
                                double tolerance) {
  const int n = static_cast<int>(points.rows());
  Eigen::VectorXd y = points.colwise().mean().transpose();
  if (n <= 1) return y;
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::VectorXd num = Eigen::VectorXd::Zero(points.cols());
    double den = 0;
    int coincident = 0;
    Eigen::VectorXd r = Eigen::VectorXd::Zero(points.cols());
    for (int i = 0; i < n; ++i) {
      const Eigen::VectorXd d = points.row(i).transpose() - y;
      const double dist = d.norm();
      if (dist < 1e-12) {
        ++coincident;
        continue;
      }
      num += points.row(i).transpose() / dist;
      den += 1.0 / dist;
      r += d / dist;
    }
    if (den == 0) break;
    Eigen::VectorXd t = num / den;
    if (coincident > 0) {  // Vardi-Zhang: y is a data point
      const double rn = r.norm();
      if (rn <= coincident) break;  // y is the median
      const double gamma = std::min(1.0, coincident / rn);
      t = (1 - gamma) * t + gamma * y;
    }
    const double step = (t - y).norm();
    y = t;
    if (step < tolerance) break;
  }
  return y;
}

AppearanceModel FitAppearance(const Eigen::MatrixXd& samples, double regularization) {
  AppearanceModel m;
  const int d = static_cast<int>(samples.cols());
  m.support = static_cast<int>(samples.rows());
  if (m.support == 0) return m;
  m.mean = WeiszfeldMedian(samples, 30, 1e-6);
  const Eigen::MatrixXd centered = samples.rowwise() - samples.colwise().mean();
  m.cov = (centered.transpose() * centered) / std::max(1, m.support - 1);
  m.cov += regularization * Eigen::MatrixXd::Identity(d, d);
  m.inv_cov = m.cov.inverse();
  return m;
}

AppearanceModel BlendAppearance(const AppearanceModel& prev, const AppearanceModel& cur,
                                double forget, double regularization) {
  if (!prev.valid()) return cur;
  if (!cur.valid()) return prev;
  AppearanceModel m;
  m.support = cur.support;
  m.mean = (1 - forget) * prev.mean + forget * cur.mean;
  m.cov = (1 - forget) * prev.cov + forget * cur.cov;
  m.cov += 1e-12 * regularization * Eigen::MatrixXd::Identity(m.cov.rows(), m.cov.cols());
  m.inv_cov = m.cov.inverse();
  return m;
}

}  // namespace stagecap
