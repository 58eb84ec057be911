// The training loop of aeropilot-train: many episodes in flight on one or
// several env servers (trainer/env_fleet.h), one actor pass per control step
// over all of them, environment stepping overlapped with gradient updates,
// the per-episode log (trainer/run_log.h), checkpoints and resume
// (trainer/run_state.h).
//
// Determinism: with the same config, seed and layout (targets x
// workers_per_target x episodes_per_worker) the run is reproducible: workers
// are served in a fixed order on one thread and updates never depend on a
// response still in flight. A server loss changes the layout, so a run that
// reconnected is not reproducible.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>

#include "rpc/client_security.h"
#include "trainer/ddpg/config.h"

namespace aeropilot::trainer {

enum class StartMode {
  kFresh,   // --out must be empty or hold no run outputs
  kResume,  // continue from out_dir/state.apck (from episode 0 if there is none)
  kForce,   // a fresh run; the run outputs already in out_dir are deleted first
};

struct TrainerOptions {
  std::vector<std::string> targets;  // HOST:PORT of env servers
  std::string out_dir;
  StartMode start = StartMode::kFresh;
  bool progress = true;                 // the progress line on stdout
  rpc::ClientSecurityOptions security;  // TLS / mTLS / token of every env connection
};

// The files a run writes into out_dir (and --force deletes): config.yaml,
// episodes.csv, summary.json, best_actor.apck, final_actor.apck, state.apck,
// actors/actor_<episode>.apck, and the *.tmp files of interrupted writes.
std::vector<std::string> RunOutputsIn(const std::string& out_dir);

enum class StopReason { kCompleted, kTimeLimit, kServerLost, kInterrupted };

struct TrainResult {
  StopReason reason = StopReason::kCompleted;
  std::string message;
  int episodes = 0;
  double best_return = 0.0;
  double final_average = 0.0;
};

class Run;

class Trainer {
 public:
  // Everything that can be wrong before the first episode: the output
  // directory (a fresh run into one holding run outputs), the connection,
  // the server's contract against the config and the server's own check of
  // the run's episode options. InvalidArgument is a usage error whose
  // message starts with the flag or config field; Unavailable: no env
  // server reachable.
  static absl::StatusOr<std::unique_ptr<Trainer>> Create(const ddpg::TrainerConfig& config,
                                                         const TrainerOptions& options);
  ~Trainer();

  // Trains to completion (or to a stop condition) and writes, in out_dir:
  // config.yaml, episodes.csv, best_actor.apck, final_actor.apck,
  // state.apck, actors/actor_<episode>.apck, summary.json. Errors: an
  // unreadable resume state, a server that rejects a request, a full disk.
  absl::StatusOr<TrainResult> Run();

 private:
  explicit Trainer(std::unique_ptr<class Run> run);
  std::unique_ptr<class Run> run_;
};

// Set from a signal handler: the loop stops at the next step, saving state.
void RequestStop();

}  // namespace aeropilot::trainer
