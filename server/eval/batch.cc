#include "server/eval/batch.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "util/splitmix64.h"

namespace aeropilot::eval {

uint64_t SeedFor(uint64_t seed, uint64_t i) {
  util::SplitMix64 a(seed);
  util::SplitMix64 b(a.Next() ^ (i * 0xd1b54a32d192ed03ULL));
  return b.Next();
}

sim::AeroScale DrawAeroScale(uint64_t seed, double u) {
  util::SplitMix64 rng(seed);
  sim::AeroScale s;
  for (double& f : s) f = rng.Uniform(1.0 - u, 1.0 + u);
  return s;
}

size_t ParallelFor(size_t n, int threads, const std::atomic<bool>* stop,
                   const std::function<void(size_t)>& fn) {
  std::atomic<size_t> next{0};
  std::atomic<size_t> ran{0};
  auto worker = [&] {
    for (;;) {
      if (stop && stop->load(std::memory_order_relaxed)) return;
      const size_t i = next.fetch_add(1);
      if (i >= n) return;
      fn(i);
      ran.fetch_add(1);
    }
  };
  const int extra = static_cast<int>(std::min<size_t>(n, std::max(1, threads))) - 1;
  std::vector<std::thread> pool;
  for (int t = 0; t < extra; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return ran.load();
}

bool RunEpisodes(const GainPolicy& policy, const std::vector<sim::EpisodeConfig>& configs,
                 int decision_interval, bool keep_trajectories, int threads,
                 const std::atomic<bool>* stop, std::atomic<uint32_t>* done,
                 std::vector<EpisodeRun>* runs) {
  runs->assign(configs.size(), EpisodeRun{});
  const size_t ran = ParallelFor(configs.size(), threads, stop, [&](size_t i) {
    (*runs)[i] = RunEpisode(policy, configs[i], decision_interval, keep_trajectories, stop);
    if (done && !(*runs)[i].stopped) done->fetch_add(1, std::memory_order_relaxed);
  });
  return ran == configs.size() && !(stop && stop->load());
}

namespace {

double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::nan("");
  const double pos = q * (sorted.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  if (i + 1 >= sorted.size()) return sorted.back();
  const double f = pos - i;
  if (f == 0.0) return sorted[i];
  // inf - inf would be NaN: an interpolation touching +inf is +inf.
  if (std::isinf(sorted[i + 1]) || std::isinf(sorted[i])) return sorted[i + 1];
  return sorted[i] + f * (sorted[i + 1] - sorted[i]);
}

MetricStats Stats(const std::string& name, std::vector<double> v, bool higher_is_better) {
  MetricStats s;
  s.metric = name;
  std::sort(v.begin(), v.end());
  s.median = Quantile(v, 0.5);
  s.p10 = Quantile(v, 0.1);
  s.p90 = Quantile(v, 0.9);
  s.worst = v.empty() ? std::nan("") : (higher_is_better ? v.front() : v.back());
  double sum = 0;
  size_t n = 0;
  for (double x : v) {
    if (std::isfinite(x)) {
      sum += x;
      ++n;
    }
  }
  s.mean = n ? sum / n : std::nan("");
  return s;
}

}  // namespace

BatchSummary Summarise(const std::vector<EpisodeRun>& runs) {
  BatchSummary s;
  s.episodes = runs.size();
  if (runs.empty()) return s;
  std::vector<double> all_returns, ret, rise, over, under, settle, sse, pd, pdd, fin;
  size_t stable = 0;
  for (const auto& r : runs) {
    const auto& m = r.metrics;
    stable += m.stable;
    all_returns.push_back(m.episode_return);
    if (m.terminated) {
      ++s.diverged;
      continue;
    }
    ret.push_back(m.episode_return);
    rise.push_back(m.step.rise_time_s);
    over.push_back(m.step.overshoot_pct);
    under.push_back(m.step.undershoot_pct);
    settle.push_back(m.step.settling_time_s);
    sse.push_back(m.step.steady_state_error_pct);
    pd.push_back(m.peak_abs_delta_rad);
    pdd.push_back(m.peak_abs_delta_dot_rad_s);
    fin.push_back(m.step.final_error_pct);
  }
  s.fraction_stable = static_cast<double>(stable) / runs.size();
  s.metrics = {Stats("episode_return", ret, true),
               Stats("rise_time_s", rise, false),
               Stats("overshoot_pct", over, false),
               Stats("undershoot_pct", under, false),
               Stats("settling_time_s", settle, false),
               Stats("steady_state_error_pct", sse, false),
               Stats("peak_abs_delta_rad", pd, false),
               Stats("peak_abs_delta_dot_rad_s", pdd, false),
               Stats("final_error_pct", fin, false)};
  std::sort(all_returns.begin(), all_returns.end());
  s.median_return = Quantile(all_returns, 0.5);
  return s;
}

}  // namespace aeropilot::eval
