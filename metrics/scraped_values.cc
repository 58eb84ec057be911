#include "metrics/scraped_values.h"

#include <prometheus/client_metric.h>
#include <prometheus/metric_family.h>

namespace aeropilot::metrics {

std::vector<prometheus::MetricFamily> ScrapedValues::Collect() const {
  std::vector<prometheus::MetricFamily> families;
  for (const ScrapedValue& v : read_()) {
    prometheus::ClientMetric sample;
    if (v.type == prometheus::MetricType::Counter) {
      sample.counter.value = v.value;
    } else {
      sample.gauge.value = v.value;
    }
    families.push_back(prometheus::MetricFamily{v.name, v.help, v.type, {sample}});
  }
  return families;
}

}  // namespace aeropilot::metrics
