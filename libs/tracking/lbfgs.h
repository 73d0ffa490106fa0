#pragma once
// The L-BFGS settings every fit in libs/tracking uses (Ceres'
// GradientProblemSolver): tight tolerances, so the iteration budget decides
// when a fit stops; silent.

#include <ceres/ceres.h>

namespace stagecap {

inline ceres::GradientProblemSolver::Options LbfgsSolverOptions(int max_iterations) {
  ceres::GradientProblemSolver::Options so;
  so.line_search_direction_type = ceres::LBFGS;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-10;
  so.logging_type = ceres::SILENT;
  return so;
}

}  // namespace stagecap
