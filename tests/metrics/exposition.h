// A strict reader of Prometheus' text exposition format (version 0.0.4), for
// the metrics tests: what a real Prometheus would accept, and more. Every
// sample must belong to a family declared by "# TYPE" before it (histograms:
// NAME_bucket with an "le" label, NAME_sum, NAME_count; summaries: NAME with
// "quantile", NAME_sum, NAME_count), label names and values well formed and
// escaped, values numbers, no series twice, no family declared twice, and
// each histogram's buckets cumulative in "le" order ending at +Inf == _count.
// A violation is an error naming the line.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace aeropilot::testing {

using Labels = std::map<std::string, std::string>;

struct Sample {
  std::string name;  // as written (NAME_bucket, NAME_sum, ...)
  Labels labels;
  double value = 0;
};

struct Family {
  std::string type;  // counter, gauge, histogram, summary, untyped
  std::string help;
  std::vector<Sample> samples;
};

class Exposition {
 public:
  static absl::StatusOr<Exposition> Parse(const std::string& text);

  const std::map<std::string, Family>& families() const { return families_; }
  bool Has(const std::string& family) const { return families_.count(family) > 0; }
  // The value of sample `name` whose labels are exactly `labels` (0 if absent:
  // a counter not yet incremented is not exposed).
  double Value(const std::string& name, const Labels& labels = {}) const;
  // Whether that exact series is exposed.
  bool HasSeries(const std::string& name, const Labels& labels = {}) const;

 private:
  std::map<std::string, Family> families_;
};

}  // namespace aeropilot::testing
