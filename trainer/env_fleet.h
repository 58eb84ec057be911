// The trainer's env connections: workers_per_target Session streams per
// env server, each with episodes_per_worker slots. It owns connecting,
// reconnecting with backoff (0.5 s doubling to 10 s), which slot holds
// which server episode, and the in-flight / abandoned counts. A broken
// stream drops its worker's episodes (abandoned: they are not logged) and
// the worker is retried later; the others keep training.
//
// Slots are numbered worker-major (worker w, slot k: w * episodes_per_worker
// + k); every pass over slots is in that order, so a run whose streams never
// break is reproducible.
//
// On the wire every Reset and Step is columnar (env.proto, "Columnar
// batches"): ids, actions and results travel as packed arrays, not one
// message per episode. The callbacks still see one v1::EpisodeResult per
// episode, filled from its row of the reply (the same values bit for bit as
// the per-episode form gives) into one message the fleet reuses.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>
#include <google/protobuf/repeated_field.h>

#include "aeropilot/v1/env.pb.h"
#include "rpc/client_security.h"
#include "trainer/env_session.h"

namespace aeropilot::trainer {

struct FleetOptions {
  std::vector<std::string> targets;  // HOST:PORT
  rpc::ClientSecurityOptions security;
  int workers_per_target = 1;
  int episodes_per_worker = 8;
};

class EnvFleet {
 public:
  using Clock = std::chrono::steady_clock;

  explicit EnvFleet(const FleetOptions& options);

  // Opens every worker's stream (waiting at most `timeout` each). Fails
  // (Unavailable, with the last error) if none is reachable.
  absl::Status Connect(std::chrono::milliseconds timeout);
  // Retries the workers that are down and whose backoff has expired, with
  // short attempts (the others keep training meanwhile).
  void ReconnectDue();
  bool any_up() const;
  // An open session for one-off requests (GetSpec, the options check);
  // nullptr if no worker is up.
  EnvSession* AnySession();

  // Starts episodes in idle slots of the workers that are up, in slot order,
  // while fewer than `wanted` episodes are in flight: one Reset per worker,
  // with options_for(slot) for each; started(slot, result) for each new
  // episode (its error stops the call). A server that rejects the reset is an error (FailedPrecondition,
  // the server's message): the options were checked before training.
  absl::Status StartEpisodes(int64_t wanted,
                             const std::function<v1::EpisodeOptions(int slot)>& options_for,
                             const std::function<absl::Status(int slot, const v1::EpisodeResult&)>& started);

  // Live slots of up workers, in slot order.
  std::vector<int> LiveSlots() const;
  // One Step per up worker with live episodes; action_of(slot, action) fills
  // each live slot's action.
  void SendSteps(const std::function<void(int slot, google::protobuf::RepeatedField<double>*)>& action_of);
  // The results of the steps sent, worker by worker, slot by slot:
  // result(slot, r) returns whether that episode is over (its slot is then
  // idle). An in-band error is FailedPrecondition (a bug in the request).
  absl::Status ReceiveSteps(const std::function<absl::StatusOr<bool>(int slot, const v1::EpisodeResult&)>& result);

  // Ends every stream (the servers free their episodes).
  void Close();

  int slot_count() const;
  int64_t in_flight() const { return in_flight_; }
  int64_t abandoned() const { return abandoned_; }
  int64_t reconnects() const { return reconnects_; }

 private:
  struct Slot {
    uint64_t episode_id = 0;  // the server's id; 0 before the first reset on a stream
    bool live = false;
  };
  struct Worker {
    std::unique_ptr<EnvSession> session;
    std::vector<Slot> slots;
    bool up = false;
    bool sent = false;
    std::vector<uint64_t> sent_ids;  // the ids of the step in flight, in row order
    // Reused across steps (their buffers keep their capacity).
    v1::SessionRequest step_request;
    v1::SessionResponse step_response;
    std::vector<double> actions;
    Clock::time_point retry_at;
    double backoff_s = 0.5;
  };

  bool Reconnect(Worker& w, std::chrono::milliseconds timeout);
  // Lost stream (`why`): its episodes are abandoned, it is retried after the backoff.
  void Down(Worker& w, const absl::Status& why);
  void DropSlots(Worker& w);
  void BackOff(Worker& w);

  FleetOptions options_;
  std::vector<Worker> workers_;
  v1::EpisodeResult row_;  // the row handed to the callbacks
  google::protobuf::RepeatedField<double> action_;  // what action_of fills
  int64_t in_flight_ = 0, abandoned_ = 0, reconnects_ = 0;
  absl::Status last_connect_error_;
};

}  // namespace aeropilot::trainer
