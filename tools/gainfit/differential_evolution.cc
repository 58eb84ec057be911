#include "tools/gainfit/differential_evolution.h"

#include <algorithm>
#include <random>

namespace aeropilot::tools {

DifferentialEvolutionResult DifferentialEvolution(
    const std::function<double(const std::vector<double>&)>& f, const std::vector<double>& lower,
    const std::vector<double>& upper, const std::vector<std::vector<double>>& initial,
    const DifferentialEvolutionOptions& o) {
  const size_t dim = lower.size();
  const int np = std::max(o.population, 4);  // rand/1 needs three others
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto in_box = [&](std::vector<double> x) {
    for (size_t d = 0; d < dim; ++d) {
      const double w = upper[d] - lower[d];
      // Reflect at the walls (once is enough for |F (b - c)| < 2 w), then clamp.
      if (x[d] < lower[d]) x[d] = lower[d] + (lower[d] - x[d]);
      if (x[d] > upper[d]) x[d] = upper[d] - (x[d] - upper[d]);
      x[d] = std::clamp(x[d], lower[d], lower[d] + w);
    }
    return x;
  };
  std::vector<std::vector<double>> pop(np);
  std::vector<double> cost(np);
  int evals = 0;
  for (int i = 0; i < np; ++i) {
    if (i < static_cast<int>(initial.size())) {
      pop[i] = in_box(initial[i]);
    } else {
      pop[i].resize(dim);
      for (size_t d = 0; d < dim; ++d) pop[i][d] = lower[d] + unit(rng) * (upper[d] - lower[d]);
    }
    cost[i] = f(pop[i]);
    ++evals;
  }
  std::uniform_int_distribution<int> pick(0, np - 1);
  std::uniform_int_distribution<size_t> pick_dim(0, dim - 1);
  while (evals < o.max_evaluations) {
    for (int i = 0; i < np && evals < o.max_evaluations; ++i) {
      int a, b, c;
      do a = pick(rng); while (a == i);
      do b = pick(rng); while (b == i || b == a);
      do c = pick(rng); while (c == i || c == a || c == b);
      const size_t forced = pick_dim(rng);  // at least one coordinate from the mutant
      std::vector<double> trial = pop[i];
      for (size_t d = 0; d < dim; ++d) {
        if (d == forced || unit(rng) < o.crossover) {
          trial[d] = pop[a][d] + o.weight * (pop[b][d] - pop[c][d]);
        }
      }
      trial = in_box(std::move(trial));
      const double ft = f(trial);
      ++evals;
      if (ft <= cost[i]) {
        pop[i] = std::move(trial);
        cost[i] = ft;
      }
    }
  }
  const int best = static_cast<int>(std::min_element(cost.begin(), cost.end()) - cost.begin());
  return {pop[best], cost[best], evals};
}

}  // namespace aeropilot::tools
