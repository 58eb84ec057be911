// Derivative-free minimisation (Nelder-Mead simplex with the standard
// coefficients 1, 2, 0.5, 0.5), for fitting gains to non-smooth returns.
#pragma once

#include <functional>
#include <vector>

namespace aeropilot::tools {

struct NelderMeadResult {
  std::vector<double> x;
  double f;
  int evaluations;
};

// Minimises f from x0 with initial simplex steps `step` (one per
// coordinate); stops after max_evals or when the simplex's f-spread < ftol.
NelderMeadResult NelderMead(const std::function<double(const std::vector<double>&)>& f,
                            std::vector<double> x0, const std::vector<double>& step,
                            int max_evals, double ftol);

}  // namespace aeropilot::tools
