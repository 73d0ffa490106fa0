#pragma once
// Per-material appearance models in feature space: the geometric median
// (Weiszfeld) as the centre and the sample covariance, regularised
// (C + lambda I) so it stays invertible; the data cost is the Mahalanobis
// distance. Models carry over between frames with a forgetting factor.

#include <vector>

#include <Eigen/Core>

namespace stagecap {

// Geometric median of the rows of `points` (N x D) by Weiszfeld's algorithm
// (with the Vardi-Zhang fix when an iterate hits a data point), from
// `start` (D; e.g. the previous frame's median) or, when null, the mean.
Eigen::VectorXd WeiszfeldMedian(const Eigen::MatrixXd& points, int max_iterations = 50,
                                double tolerance = 1e-9, const Eigen::VectorXd* start = nullptr);

struct AppearanceModel {
  Eigen::VectorXd mean;     // D (the geometric median)
  Eigen::MatrixXd inv_cov;  // D x D
  Eigen::MatrixXd cov;
  int support = 0;  // samples the model came from
  bool valid() const { return support > 0; }
  // Squared Mahalanobis distance.
  double Distance2(const Eigen::VectorXd& f) const { return (f - mean).dot(inv_cov * (f - mean)); }
};

// Fits a model to samples (rows). `regularization` is added to the diagonal.
// centre_start: where the median's iterations begin (the previous frame's
// centre: about half the iterations of the mean's start; null = the mean).
// median = false: the centre is the samples' mean (no Weiszfeld iterations).
AppearanceModel FitAppearance(const Eigen::MatrixXd& samples, double regularization,
                              const Eigen::VectorXd* centre_start = nullptr, bool median = true);

// previous <- (1 - forget) previous + forget current (centres and
// covariances), or current when previous is invalid.
AppearanceModel BlendAppearance(const AppearanceModel& previous, const AppearanceModel& current,
                                double forget, double regularization);

// A mixture of K models for a multi-modal class (the cluttered background):
// k-means (Lloyd) on the samples, seeded by `previous`'s centres when it has
// K components (so components keep their identity between frames) or by
// farthest-point sampling otherwise; then one FitAppearance per cluster.
// Clusters with fewer than 2 x D samples are dropped. Deterministic.
std::vector<AppearanceModel> FitMixture(const Eigen::MatrixXd& samples, int components,
                                        const std::vector<AppearanceModel>& previous,
                                        double regularization, int iterations = 8);

// Component-wise BlendAppearance when both mixtures have the same size,
// otherwise `current`.
std::vector<AppearanceModel> BlendMixture(const std::vector<AppearanceModel>& previous,
                                          const std::vector<AppearanceModel>& current,
                                          double forget, double regularization);

// min_k Mahalanobis distance (not squared) of f to the mixture; +inf if empty.
double MixtureDistance(const std::vector<AppearanceModel>& mixture, const Eigen::VectorXd& f);

}  // namespace stagecap
