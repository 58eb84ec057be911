// Global derivative-free minimisation in a box: differential evolution
// (DE/rand/1/bin, Storn and Price), seeded, for the per-episode bound of
// constant gains, whose returns have several local optima (a local simplex
// search stops at the first).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace aeropilot::tools {

struct DifferentialEvolutionOptions {
  int population = 20;
  double weight = 0.7;       // F: scale of the difference vector
  double crossover = 0.9;    // CR: probability of taking a mutant coordinate
  int max_evaluations = 600; // including the initial population
  uint64_t seed = 1;
};

struct DifferentialEvolutionResult {
  std::vector<double> x;
  double f;
  int evaluations;
};

// Minimises f over the box [lower, upper] (same sizes, lower < upper). The
// first population members are `initial` (each inside the box, clamped if
// not), the rest uniform in the box; mutants leaving the box are reflected
// back into it. The same seed and inputs give the same result.
DifferentialEvolutionResult DifferentialEvolution(
    const std::function<double(const std::vector<double>&)>& f, const std::vector<double>& lower,
    const std::vector<double>& upper, const std::vector<std::vector<double>>& initial,
    const DifferentialEvolutionOptions& options);

}  // namespace aeropilot::tools
