// Metrics whose values a server already keeps (e.g. EnvCore's atomic
// counters), read when Prometheus scrapes instead of updated on the hot path:
// a prometheus::Collectable that calls `read` on every scrape and exposes
// what it returns, one unlabelled sample per value.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/metric_type.h>

namespace aeropilot::metrics {

struct ScrapedValue {
  std::string name;  // "aeropilot_env_steps_total"
  std::string help;
  prometheus::MetricType type;  // Counter or Gauge
  double value;
};

class ScrapedValues final : public prometheus::Collectable {
 public:
  // `read` is called from the endpoint's HTTP threads; it must be thread-safe
  // and must stay callable while this object is registered.
  explicit ScrapedValues(std::function<std::vector<ScrapedValue>()> read)
      : read_(std::move(read)) {}

  std::vector<prometheus::MetricFamily> Collect() const override;

 private:
  const std::function<std::vector<ScrapedValue>()> read_;
};

}  // namespace aeropilot::metrics
