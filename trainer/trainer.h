// The training loop of aeropilot-train: many episodes in flight on one or
// several env servers (one Session stream per worker, one Step message per
// worker per control step), environment stepping overlapped with gradient
// updates, per-episode log, checkpoints and resume.
//
// Determinism: with the same config, seed and layout (targets x
// workers_per_target x episodes_per_worker) the run is reproducible: workers
// are served in a fixed order on one thread and updates never depend on a
// response still in flight. A server loss changes the layout, so a run that
// reconnected is not reproducible.
#pragma once

#include <string>
#include <vector>

#include "rpc/client_security.h"
#include "trainer/ddpg/config.h"

namespace aeropilot::trainer {

struct TrainerOptions {
  std::vector<std::string> targets;  // HOST:PORT of env servers
  std::string out_dir;
  bool resume = false;               // continue from out_dir/state.apck
  bool progress = true;              // the progress line on stdout
  rpc::ClientSecurityOptions security;  // TLS / mTLS / token of every env connection
};

enum class StopReason { kCompleted, kTimeLimit, kServerLost, kInterrupted };

struct TrainResult {
  StopReason reason = StopReason::kCompleted;
  std::string message;
  int episodes = 0;
  double best_return = 0.0;
  double final_average = 0.0;
};

// Runs training to completion (or to a stop condition) and writes, in
// out_dir: config.yaml (effective), episodes.csv, best_actor.apck,
// final_actor.apck, state.apck, actors/actor_<episode>.apck, summary.json.
// Throws std::runtime_error for unusable settings (e.g. no server reachable
// at start, an unreadable resume state).
TrainResult Train(const ddpg::TrainerConfig& config, const TrainerOptions& options);

// Set from a signal handler: the loop stops at the next step, saving state.
void RequestStop();

}  // namespace aeropilot::trainer
