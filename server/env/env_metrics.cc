#include "server/env/env_metrics.h"

#include <vector>

namespace aeropilot::env {

std::shared_ptr<metrics::ScrapedValues> MakeEnvCoreMetrics(const EnvCore* core) {
  return std::make_shared<metrics::ScrapedValues>([core] {
    v1::StatsResponse s;
    core->Stats(&s);
    using prometheus::MetricType;
    const auto d = [](uint64_t v) { return static_cast<double>(v); };
    return std::vector<metrics::ScrapedValue>{
        {"aeropilot_env_live_episodes", "Episodes alive now (unary and Session)",
         MetricType::Gauge, d(s.live_episodes())},
        {"aeropilot_env_live_sessions", "Session streams open now", MetricType::Gauge,
         d(s.live_sessions())},
        {"aeropilot_env_max_episodes", "Live episodes this server allows (--max-episodes)",
         MetricType::Gauge, d(core->config().limits.max_episodes)},
        {"aeropilot_env_episodes_created_total", "Episodes created by Reset since start",
         MetricType::Counter, d(s.episodes_created())},
        {"aeropilot_env_steps_total", "Episode steps taken since start", MetricType::Counter,
         d(s.env_steps())},
        {"aeropilot_env_episodes_expired_total",
         "Unary-Reset episodes freed after --idle-expiry-s without a call", MetricType::Counter,
         d(s.episodes_expired())},
        {"aeropilot_env_sessions_opened_total", "Session streams opened since start",
         MetricType::Counter, d(s.sessions_opened())},
    };
  });
}

}  // namespace aeropilot::env
