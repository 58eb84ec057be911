#include "trainer/run_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "nn/tensor_archive.h"

namespace aeropilot::trainer {

namespace fs = std::filesystem;

absl::StatusOr<RunLog> RunLog::Open(const std::string& dir, const std::vector<std::string>& action_names,
                                    std::optional<int64_t> keep_rows, std::FILE* progress) {
  const std::string path = (fs::path(dir) / "episodes.csv").string();
  std::string kept;
  if (keep_rows) {
    // The header and the rows of the episodes the state counts.
    std::ifstream in(path);
    int64_t n = 0;
    for (std::string line; n <= *keep_rows && std::getline(in, line) && !in.eof(); ++n) kept += line + "\n";
    if (n <= *keep_rows && *keep_rows > 0)
      return absl::FailedPreconditionError(
          path + ": holds " + std::to_string(std::max<int64_t>(0, n - 1)) +
          " complete rows, the state counts " + std::to_string(*keep_rows) + " episodes");
  }
  if (kept.empty()) {
    std::ostringstream header;
    header << "episode,return,average,steps,wall_s,sigma,diverged,seed,alpha0_deg,mach0,h0_m";
    for (const auto& name : action_names) header << ",mean_" << name;
    kept = header.str() + "\n";
  }
  if (absl::Status s = nn::WriteFileAtomically(path, kept); !s.ok()) return s;
  RunLog log(dir, progress);
  log.csv_.open(path, std::ios::app);
  if (!log.csv_) return absl::PermissionDeniedError("cannot append to '" + path + "'");
  return log;
}

absl::Status RunLog::Append(const EpisodeRow& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%.9g,%.9g,%d,%.3f,%.6g,%d,%llu,%.6g,%.6g,%.6g",
                static_cast<long long>(r.episode), r.ret, r.average, r.steps, r.wall_s, r.sigma,
                r.diverged ? 1 : 0, static_cast<unsigned long long>(r.seed), r.alpha0_deg, r.mach0,
                r.h0_m);
  csv_ << buf;
  for (double a : r.mean_action) {
    std::snprintf(buf, sizeof buf, ",%.6g", a);
    csv_ << buf;
  }
  csv_ << "\n";
  csv_.flush();
  if (!csv_) return absl::DataLossError("cannot write '" + (fs::path(dir_) / "episodes.csv").string() + "'");
  return absl::OkStatus();
}

void RunLog::Sync() {
  csv_.flush();
  // fsync through a second descriptor: the ofstream does not expose its own.
  const int fd = ::open((fs::path(dir_) / "episodes.csv").c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void RunLog::Progress(const ProgressView& v, bool force) {
  if (!force && v.now_s - last_progress_s_ < 1.0) return;
  const double dt = last_progress_s_ < 0 ? v.now_s : v.now_s - last_progress_s_;
  const double sps = dt > 0 ? (v.env_steps - last_progress_steps_) / dt : 0.0;
  last_progress_s_ = v.now_s;
  last_progress_steps_ = v.env_steps;
  if (!progress_) return;
  const double remaining_steps = static_cast<double>(v.episodes - v.completed) * v.max_steps -
                                 v.in_flight * v.max_steps / 2.0;
  const double eta = sps > 0 ? std::max(0.0, remaining_steps) / sps : 0.0;
  std::fprintf(progress_,
               "episode %lld/%d | avg(%d) %.4g | best %.4g | %.0f steps/s | sigma %.3g | ETA %.0f s\n",
               static_cast<long long>(v.completed), v.episodes, v.average_window, v.average.value_or(0.0),
               v.best_return.value_or(0.0), sps, v.sigma, eta);
  std::fflush(progress_);
}

absl::Status RunLog::WriteSummary(const nlohmann::json& summary) const {
  return nn::WriteFileAtomically((fs::path(dir_) / "summary.json").string(), summary.dump(2) + "\n");
}

}  // namespace aeropilot::trainer
