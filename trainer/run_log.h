// What a run reports as it goes, in its output directory: episodes.csv (one
// row per finished episode, appended and flushed as it finishes), the
// progress line on stdout (at most once a second), and summary.json at the
// end. The column set and formats are documented in docs/trainer.md.
#pragma once

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>
#include <nlohmann/json.hpp>

namespace aeropilot::trainer {

struct EpisodeRow {
  int64_t episode = 0;  // 1-based, in finishing order
  double ret = 0.0, average = 0.0;
  int steps = 0;
  double wall_s = 0.0, sigma = 0.0;
  bool diverged = false;
  uint64_t seed = 0;
  double alpha0_deg = 0, mach0 = 0, h0_m = 0;
  std::vector<double> mean_action;
};

// One progress line's inputs.
struct ProgressView {
  double now_s = 0.0;  // run wall time
  int64_t env_steps = 0, completed = 0, in_flight = 0;
  int episodes = 0, average_window = 0, max_steps = 0;
  std::optional<double> average, best_return;
  double sigma = 0.0;
};

class RunLog {
 public:
  // Opens DIR/episodes.csv with the header for `action_names`. With
  // `keep_rows` (a resume) the first keep_rows rows are kept and later ones
  // (episodes that run again, a row torn by a kill) dropped; it fails if the
  // file holds fewer. The file is rewritten atomically first, so a kill
  // mid-way leaves the old one. `progress`: where progress lines go (nullptr: none).
  static absl::StatusOr<RunLog> Open(const std::string& dir, const std::vector<std::string>& action_names,
                                     std::optional<int64_t> keep_rows, std::FILE* progress);

  absl::Status Append(const EpisodeRow& row);
  // Makes the rows appended so far durable (before a state names them).
  void Sync();
  // Prints a progress line if `force` or a second passed since the last.
  void Progress(const ProgressView& view, bool force);
  // Writes DIR/summary.json atomically.
  absl::Status WriteSummary(const nlohmann::json& summary) const;

 private:
  RunLog(std::string dir, std::FILE* progress) : dir_(std::move(dir)), progress_(progress) {}

  std::string dir_;
  std::FILE* progress_;
  std::ofstream csv_;
  double last_progress_s_ = -1.0;
  int64_t last_progress_steps_ = 0;
};

}  // namespace aeropilot::trainer
