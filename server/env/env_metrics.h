// The env server's own Prometheus metrics, read from EnvCore's counters when
// Prometheus scrapes (so stepping pays nothing for them):
//
//   aeropilot_env_live_episodes            gauge    episodes alive now
//   aeropilot_env_live_sessions            gauge    Session streams open now
//   aeropilot_env_max_episodes             gauge    the --max-episodes limit
//   aeropilot_env_episodes_created_total   counter  episodes made by Reset
//   aeropilot_env_steps_total              counter  episode steps taken
//   aeropilot_env_episodes_expired_total   counter  unary episodes freed idle
//   aeropilot_env_sessions_opened_total    counter  Session streams opened
//
// docs/operations.md explains each and the alerts built on them.
#pragma once

#include <memory>

#include "metrics/scraped_values.h"
#include "server/env/env_core.h"

namespace aeropilot::env {

// `core` must outlive the collectable's registration.
std::shared_ptr<metrics::ScrapedValues> MakeEnvCoreMetrics(const EnvCore* core);

}  // namespace aeropilot::env
