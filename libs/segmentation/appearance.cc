#include "segmentation/appearance.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

namespace stagecap {

Eigen::VectorXd WeiszfeldMedian(const Eigen::MatrixXd& points, int max_iterations, double tolerance,
                                const Eigen::VectorXd* start) {
  const int n = static_cast<int>(points.rows()), dims = static_cast<int>(points.cols());
  Eigen::VectorXd y = points.colwise().mean().transpose();
  if (n <= 1) return y;
  if (start != nullptr && start->size() == dims && start->allFinite()) y = *start;
  // Column-major copy with one point per column (contiguous per point) and
  // plain loops over it: the iterations allocate nothing, and the distance
  // loop is not an expression of dynamic-size temporaries (11 medians per
  // view and frame, up to 1000 points each).
  const Eigen::MatrixXd pts = points.transpose();
  const double* data = pts.data();
  std::vector<double> num(dims), r(dims), t(dims);
  for (int it = 0; it < max_iterations; ++it) {
    std::fill(num.begin(), num.end(), 0.0);
    std::fill(r.begin(), r.end(), 0.0);
    double den = 0;
    int coincident = 0;
    for (int i = 0; i < n; ++i) {
      const double* p = data + static_cast<size_t>(i) * dims;
      double d2 = 0;
      for (int k = 0; k < dims; ++k) d2 += (p[k] - y[k]) * (p[k] - y[k]);
      const double dist = std::sqrt(d2);
      if (dist < 1e-12) {
        ++coincident;
        continue;
      }
      const double w = 1.0 / dist;
      for (int k = 0; k < dims; ++k) {
        num[k] += w * p[k];
        r[k] += w * (p[k] - y[k]);
      }
      den += w;
    }
    if (den == 0) break;
    for (int k = 0; k < dims; ++k) t[k] = num[k] / den;
    if (coincident > 0) {  // Vardi-Zhang: y is a data point
      double rn2 = 0;
      for (int k = 0; k < dims; ++k) rn2 += r[k] * r[k];
      const double rn = std::sqrt(rn2);
      if (rn <= coincident) break;  // y is the median
      const double gamma = std::min(1.0, coincident / rn);
      for (int k = 0; k < dims; ++k) t[k] = (1 - gamma) * t[k] + gamma * y[k];
    }
    double step2 = 0;
    for (int k = 0; k < dims; ++k) {
      step2 += (t[k] - y[k]) * (t[k] - y[k]);
      y[k] = t[k];
    }
    if (std::sqrt(step2) < tolerance) break;
  }
  return y;
}

AppearanceModel FitAppearance(const Eigen::MatrixXd& samples, double regularization,
                              const Eigen::VectorXd* centre_start, bool median) {
  AppearanceModel m;
  const int d = static_cast<int>(samples.cols());
  m.support = static_cast<int>(samples.rows());
  if (m.support == 0) return m;
  // Steps below 1e-4 (features span about [-1, 1]; the covariances'
  // regularisation alone is 0.03 sigma) move no distance that matters.
  m.mean = median ? WeiszfeldMedian(samples, 30, 1e-4, centre_start)
                  : Eigen::VectorXd(samples.colwise().mean().transpose());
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

std::vector<AppearanceModel> FitMixture(const Eigen::MatrixXd& samples, int components,
                                        const std::vector<AppearanceModel>& previous,
                                        double regularization, int iterations) {
  const int n = static_cast<int>(samples.rows()), d = static_cast<int>(samples.cols());
  std::vector<AppearanceModel> out;
  if (n == 0 || components < 1) return out;
  const int k = std::min(components, n);
  Eigen::MatrixXd centres(k, d);
  if (static_cast<int>(previous.size()) == k && previous[0].mean.size() == d) {
    for (int c = 0; c < k; ++c) centres.row(c) = previous[c].mean.transpose();
  } else {
    // Farthest-point seeding from the sample nearest the mean.
    const Eigen::RowVectorXd mean = samples.colwise().mean();
    int first = 0;
    (samples.rowwise() - mean).rowwise().squaredNorm().minCoeff(&first);
    centres.row(0) = samples.row(first);
    Eigen::VectorXd nearest = (samples.rowwise() - centres.row(0)).rowwise().squaredNorm();
    for (int c = 1; c < k; ++c) {
      int far = 0;
      nearest.maxCoeff(&far);
      centres.row(c) = samples.row(far);
      nearest = nearest.cwiseMin((samples.rowwise() - centres.row(c)).rowwise().squaredNorm());
    }
  }
  // Lloyd iterations on column-major copies (one point / centre per column).
  const Eigen::MatrixXd pts = samples.transpose();
  Eigen::MatrixXd cts = centres.transpose();
  std::vector<int> assign(n, 0);
  Eigen::MatrixXd sum(d, k);
  Eigen::VectorXi count(k);
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double d2 = (cts.col(c) - pts.col(i)).squaredNorm();
        if (d2 < best) {
          best = d2;
          assign[i] = c;
        }
      }
    }
    sum.setZero();
    count.setZero();
    for (int i = 0; i < n; ++i) {
      sum.col(assign[i]) += pts.col(i);
      ++count(assign[i]);
    }
    for (int c = 0; c < k; ++c) {
      if (count(c) > 0) cts.col(c) = sum.col(c) / count(c);
    }
  }
  for (int c = 0; c < k; ++c) {
    std::vector<int> rows;
    for (int i = 0; i < n; ++i) {
      if (assign[i] == c) rows.push_back(i);
    }
    if (static_cast<int>(rows.size()) < 2 * d) continue;
    Eigen::MatrixXd s(rows.size(), d);
    for (size_t r = 0; r < rows.size(); ++r) s.row(r) = samples.row(rows[r]);
    const bool matched = static_cast<int>(previous.size()) == k && previous[c].mean.size() == d;
    out.push_back(FitAppearance(s, regularization, matched ? &previous[c].mean : nullptr));
  }
  return out;
}

std::vector<AppearanceModel> BlendMixture(const std::vector<AppearanceModel>& previous,
                                          const std::vector<AppearanceModel>& current,
                                          double forget, double regularization) {
  if (previous.size() != current.size()) return current;
  std::vector<AppearanceModel> out(current.size());
  for (size_t c = 0; c < current.size(); ++c)
    out[c] = BlendAppearance(previous[c], current[c], forget, regularization);
  return out;
}

double MixtureDistance(const std::vector<AppearanceModel>& mixture, const Eigen::VectorXd& f) {
  double best = std::numeric_limits<double>::infinity();
  for (const AppearanceModel& m : mixture) best = std::min(best, m.Distance2(f));
  return std::sqrt(std::max(0.0, best));
}

}  // namespace stagecap
