// aeropilot-baseline-table: designs the gain-scheduled baseline on its grid
// and writes the CSV the eval server interpolates (committed as
// server/eval/data/baseline_gains.csv; a test regenerates and compares).
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "server/eval/baseline_design.h"

int main(int argc, char** argv) {
  CLI::App app{"Design the gain-scheduled three-loop baseline and write its gain table"};
  std::string out = aeropilot::eval::DefaultBaselineTablePath();
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  app.add_option("--out", out, "CSV file to write")->capture_default_str();
  app.add_option("--threads", threads, "worker threads (the table does not depend on it)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const aeropilot::eval::BaselineDesignSpec spec;
    const auto start = std::chrono::steady_clock::now();
    const auto rows = aeropilot::eval::DesignBaselineTable(spec, threads);
    const absl::Status written =
        aeropilot::eval::WriteGainTableCsv(out, rows, aeropilot::eval::BaselineTableComments(spec));
    if (!written.ok()) {
      std::fprintf(stderr, "aeropilot-baseline-table: %s\n", std::string(written.message()).c_str());
      return 1;
    }
    int meets = 0;
    for (const auto& r : rows) meets += r.meets_margins;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s: %zu grid points, %d meet GM >= %g dB and PM >= %g deg (%.2f s)\n",
                out.c_str(), rows.size(), meets, spec.min_gm_db, spec.min_pm_deg, s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aeropilot-baseline-table: %s\n", e.what());
    return 1;
  }
  return 0;
}
