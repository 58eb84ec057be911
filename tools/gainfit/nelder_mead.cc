#include "tools/gainfit/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace aeropilot::tools {

NelderMeadResult NelderMead(const std::function<double(const std::vector<double>&)>& f,
                            std::vector<double> x0, const std::vector<double>& step,
                            int max_evals, double ftol) {
  const size_t n = x0.size();
  std::vector<std::vector<double>> p(n + 1, x0);
  for (size_t i = 0; i < n; ++i) p[i + 1][i] += step[i];
  std::vector<double> fp(n + 1);
  int evals = 0;
  for (size_t i = 0; i <= n; ++i) fp[i] = f(p[i]), ++evals;

  std::vector<size_t> order(n + 1);
  auto point = [&](const std::vector<double>& c, const std::vector<double>& w, double t) {
    std::vector<double> r(n);
    for (size_t j = 0; j < n; ++j) r[j] = c[j] + t * (w[j] - c[j]);
    return r;
  };
  while (evals < max_evals) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return fp[a] < fp[b]; });
    const size_t best = order[0], worst = order[n], second = order[n - 1];
    if (std::fabs(fp[worst] - fp[best]) < ftol) break;
    std::vector<double> c(n, 0.0);
    for (size_t i = 0; i <= n; ++i) {
      if (i == worst) continue;
      for (size_t j = 0; j < n; ++j) c[j] += p[i][j] / n;
    }
    const auto xr = point(c, p[worst], -1.0);
    const double fr = f(xr);
    ++evals;
    if (fr < fp[best]) {
      const auto xe = point(c, p[worst], -2.0);
      const double fe = f(xe);
      ++evals;
      if (fe < fr) p[worst] = xe, fp[worst] = fe;
      else p[worst] = xr, fp[worst] = fr;
    } else if (fr < fp[second]) {
      p[worst] = xr, fp[worst] = fr;
    } else {
      const bool outside = fr < fp[worst];
      const auto xc = point(c, outside ? xr : p[worst], 0.5);
      const double fc = f(xc);
      ++evals;
      if (fc < std::min(fr, fp[worst])) {
        p[worst] = xc, fp[worst] = fc;
      } else {  // shrink towards the best
        for (size_t i = 0; i <= n; ++i) {
          if (i == best) continue;
          p[i] = point(p[best], p[i], 0.5);
          fp[i] = f(p[i]);
          ++evals;
        }
      }
    }
  }
  const size_t best = std::min_element(fp.begin(), fp.end()) - fp.begin();
  return {p[best], fp[best], evals};
}

}  // namespace aeropilot::tools
