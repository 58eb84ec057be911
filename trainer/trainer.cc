#include "trainer/trainer.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "nn/policy.h"
#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/exploration_noise.h"
#include "trainer/ddpg/replay_buffer.h"
#include "trainer/env_fleet.h"
#include "trainer/episode_tracker.h"
#include "trainer/run_log.h"
#include "trainer/run_setup.h"
#include "trainer/run_state.h"
#include "trainer/state_features.h"
#include "util/splitmix64.h"

namespace aeropilot::trainer {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
std::atomic<bool> g_stop{false};

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Decorrelated per-episode seeds from (run seed, episode index).
uint64_t EpisodeSeed(uint64_t run_seed, int64_t index) {
  return util::Mix64(util::Mix64(run_seed) ^ static_cast<uint64_t>(index));
}

std::string StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kCompleted: return "completed";
    case StopReason::kTimeLimit: return "time_limit";
    case StopReason::kServerLost: return "server_lost";
    case StopReason::kInterrupted: return "interrupted";
  }
  return "";
}

// A usage error about the output directory, or the run outputs deleted for --force.
absl::Status PrepareOutputDirectory(const TrainerOptions& o) {
  if (o.out_dir.empty()) return absl::InvalidArgumentError("--out: an output directory is needed");
  std::error_code ec;
  const bool exists = fs::exists(o.out_dir, ec);
  if (exists && !fs::is_directory(o.out_dir, ec))
    return absl::InvalidArgumentError("--out: '" + o.out_dir + "' is not a directory");
  if (o.start == StartMode::kFresh && exists && !fs::is_empty(o.out_dir, ec))
    return absl::InvalidArgumentError("--out: '" + o.out_dir +
                                      "' is not empty; --resume " + o.out_dir +
                                      " continues the run in it, --force deletes its run outputs "
                                      "and starts over");
  if (o.start == StartMode::kForce) {
    const std::vector<std::string> outputs = RunOutputsIn(o.out_dir);
    for (const auto& f : outputs) fs::remove(f, ec);
    if (!outputs.empty())
      spdlog::warn("--force: deleted {} outputs of an earlier run in {} (config.yaml, episodes.csv, "
                   "summary.json, *_actor.apck, state.apck, actors/)",
                   outputs.size(), o.out_dir);
  }
  return absl::OkStatus();
}

}  // namespace

std::vector<std::string> RunOutputsIn(const std::string& out_dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const char* name : {"config.yaml", "episodes.csv", "summary.json", "best_actor.apck",
                           "final_actor.apck", "state.apck"}) {
    const fs::path p = fs::path(out_dir) / name;
    if (fs::exists(p, ec)) found.push_back(p.string());
  }
  for (const fs::path& dir : {fs::path(out_dir), fs::path(out_dir) / "actors"}) {
    if (!fs::is_directory(dir, ec)) continue;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const bool snapshot = dir.filename() == "actors" && e.path().extension() == ".apck" &&
                            e.path().filename().string().rfind("actor_", 0) == 0;
      if (snapshot || e.path().extension() == nn::kTemporaryFileSuffix) found.push_back(e.path().string());
    }
  }
  if (fs::is_directory(fs::path(out_dir) / "actors", ec)) found.push_back((fs::path(out_dir) / "actors").string());
  return found;
}

// One run: the loop and the objects it drives.
class Run {
 public:
  Run(const ddpg::TrainerConfig& c, const TrainerOptions& o, RunSetup setup, std::unique_ptr<EnvFleet> fleet)
      : c_(c),
        o_(o),
        setup_(std::move(setup)),
        fleet_(std::move(fleet)),
        agent_(setup_.agent, c.seed),
        replay_(std::min<int64_t>(c.replay_capacity, static_cast<int64_t>(c.episodes) * setup_.max_steps + 1),
                setup_.observation_size, setup_.critic_observation_size, setup_.action_size),
        replay_rng_(util::Mix64(c.seed ^ 0x5eed)),
        tracker_options_{setup_.normaliser,  c.critic_observation == ddpg::CriticObservation::kFullState,
                         setup_.action_size, setup_.critic_observation_size, c.action_repeat, c.n_step,
                         c.gamma,            c.bootstrap_on_truncation},
        episodes_(fleet_->slot_count(), EpisodeTracker(&tracker_options_)),
        noise_(fleet_->slot_count()),
        starts_(fleet_->slot_count()) {
    if (c.prioritised_replay.enabled) replay_.EnablePriorities(c.prioritised_replay);
  }

  absl::StatusOr<TrainResult> Execute();

 private:
  double Now() const { return Seconds(start_, Clock::now()) + wall_offset_; }
  std::vector<double> Sigma() const { return ddpg::ScheduledSigma(c_.noise, setup_.action_size, progress_.env_steps); }
  nlohmann::json Info(const char* which) const {
    return {{"trainer", "aeropilot-train"}, {"config", c_.name}, {"seed", c_.seed},
            {"episode", progress_.completed}, {"which", which}};
  }
  // An actor as a policy: its decision interval is the run's action_repeat.
  nn::Policy PolicyOf(nn::Mlp actor, nlohmann::json info) const {
    return *nn::Policy::Create(setup_.normaliser, std::move(actor), setup_.action_map,
                               c_.env.action_mode, c_.action_repeat, std::move(info));
  }
  ProgressView Progress() const {
    return {Now(), progress_.env_steps, progress_.completed, fleet_->in_flight(), c_.episodes,
            c_.average_window, setup_.max_steps, progress_.average(),
            std::isfinite(progress_.best_return) ? std::optional(progress_.best_return) : std::nullopt,
            Sigma()[0]};
  }
  std::string Out(const std::string& name) const { return (fs::path(o_.out_dir) / name).string(); }

  // The output directory, the resumed state, the log: everything before the first episode.
  absl::Status Prepare();
  // The last updates, the final actor and state, the summary.
  absl::Status Finalize(TrainResult* result);
  absl::Status Resume();
  v1::EpisodeOptions NextEpisodeOptions(int slot);
  absl::Status StartEpisode(int slot, const v1::EpisodeResult& r);
  // One actor pass and one Step per worker; false if no episode is live.
  bool Act();
  absl::StatusOr<bool> Observe(int slot, const v1::EpisodeResult& r, int64_t* added);
  absl::Status Finish(const FinishedEpisode& f);
  void Update(int64_t n);
  absl::Status SaveState();
  absl::Status WriteSummary(const TrainResult& r);

  const ddpg::TrainerConfig c_;
  const TrainerOptions o_;
  const RunSetup setup_;
  std::unique_ptr<EnvFleet> fleet_;
  ddpg::Agent agent_;
  ddpg::ReplayBuffer replay_;
  std::mt19937_64 replay_rng_;
  ddpg::Batch batch_;
  const TrackerOptions tracker_options_;
  std::vector<EpisodeTracker> episodes_;      // per slot
  std::vector<ddpg::ExplorationNoise> noise_;  // per slot
  std::vector<EpisodeStart> starts_;           // per slot: the episode being reset
  std::optional<RunLog> log_;
  RunProgress progress_;
  int64_t abandoned_before_ = 0;  // abandoned episodes of earlier invocations
  double pending_updates_ = 0.0;
  Clock::time_point start_ = Clock::now();
  double wall_offset_ = 0.0;
  double t_act_ = 0, t_update_ = 0, t_wait_ = 0, t_reset_ = 0, t_io_ = 0;
  std::vector<float> features_ = std::vector<float>(kFullStateFeatures);
};

absl::StatusOr<TrainResult> Run::Execute() {
  if (absl::Status s = Prepare(); !s.ok()) return s;
  start_ = Clock::now();
  TrainResult result;
  std::optional<Clock::time_point> all_down_since;
  while (progress_.completed < c_.episodes) {
    if (g_stop.load()) {
      result = {StopReason::kInterrupted, "interrupted by a signal"};
      break;
    }
    if (c_.max_wall_s > 0 && Seconds(start_, Clock::now()) >= c_.max_wall_s) {
      result = {StopReason::kTimeLimit, fmt::format("stopped at the time limit run.max_wall_s = {} s", c_.max_wall_s)};
      break;
    }
    // Streams back after their backoff; new episodes in idle slots.
    fleet_->ReconnectDue();
    auto t0 = Clock::now();
    absl::Status started = fleet_->StartEpisodes(
        c_.episodes - progress_.completed, [&](int slot) { return NextEpisodeOptions(slot); },
        [&](int slot, const v1::EpisodeResult& r) { return StartEpisode(slot, r); });
    if (!started.ok()) return started;
    t_reset_ += Seconds(t0, Clock::now());
    if (!fleet_->any_up()) {
      if (!all_down_since) all_down_since = Clock::now();
      if (Seconds(*all_down_since, Clock::now()) > c_.server_loss_timeout_s) {
        result = {StopReason::kServerLost,
                  "no env server answered for " + std::to_string(c_.server_loss_timeout_s) +
                      " s (run.server_loss_timeout_s); stopped with a usable checkpoint"};
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    all_down_since.reset();

    // 1. Actions for every live episode (one actor pass), one Step message per worker.
    t0 = Clock::now();
    const bool stepping = Act();
    t_act_ += Seconds(t0, Clock::now());
    if (!stepping) continue;  // no live episode on the workers that are up
    // 2. Updates owed for the transitions of the last cycle, while the servers step.
    const int64_t n_updates = static_cast<int64_t>(pending_updates_);
    pending_updates_ -= static_cast<double>(n_updates);
    Update(n_updates);
    // 3. Results: transitions into the replay, finished episodes into the log.
    t0 = Clock::now();
    int64_t added = 0;
    absl::Status received = fleet_->ReceiveSteps(
        [&](int slot, const v1::EpisodeResult& r) { return Observe(slot, r, &added); });
    if (!received.ok()) return received;
    t_wait_ += Seconds(t0, Clock::now());
    pending_updates_ += static_cast<double>(added) * c_.updates_per_step;
    log_->Progress(Progress(), false);
  }
  if (absl::Status s = Finalize(&result); !s.ok()) return s;
  return result;
}

absl::Status Run::Prepare() {
  fs::create_directories(fs::path(o_.out_dir) / "actors");
  for (const auto& f : RunOutputsIn(o_.out_dir))  // temporary files of writes a kill interrupted
    if (fs::path(f).extension() == nn::kTemporaryFileSuffix) fs::remove(f);
  const bool resumed = o_.start == StartMode::kResume && fs::exists(Out("state.apck"));
  if (resumed) {
    if (absl::Status s = Resume(); !s.ok()) return s;
  } else if (o_.start == StartMode::kResume) {
    spdlog::warn("{}: no state.apck (the run stopped before its first checkpoint); starting at episode 0",
                 o_.out_dir);
  }
  // Pre-training belongs to a run's start: a resumed run has its networks already.
  if (!resumed && setup_.pretrain) {
    const double rms = agent_.FitActor(setup_.pretrain->obs, setup_.pretrain->u, c_.pretrain_steps,
                                       c_.pretrain_learning_rate);
    spdlog::info("actor pre-trained on {} rows of {}: rms error {:.4f} in u after {} steps",
                 setup_.pretrain->u.cols(), c_.pretrain_table, rms, c_.pretrain_steps);
  }
  // No best episode yet: a best_actor.apck on disk belongs to episodes this run does not count.
  if (progress_.best_episode < 0) fs::remove(Out("best_actor.apck"));
  std::vector<std::string> action_names;
  for (const auto& d : setup_.action_map.dims()) action_names.push_back(d.name);
  absl::StatusOr<RunLog> log = RunLog::Open(o_.out_dir, action_names,
                                            resumed ? std::optional(progress_.completed) : std::nullopt,
                                            o_.progress ? stdout : nullptr);
  if (!log.ok()) return log.status();
  log_.emplace(*std::move(log));
  if (absl::Status s = nn::WriteFileAtomically(Out("config.yaml"), ddpg::ConfigToYaml(c_)); !s.ok()) return s;

  return absl::OkStatus();
}

absl::Status Run::Finalize(TrainResult* result) {
  Update(static_cast<int64_t>(pending_updates_));  // owed for the last transitions
  fleet_->Close();
  log_->Progress(Progress(), true);
  if (absl::Status s = PolicyOf(agent_.actor(), Info("final")).Save(Out("final_actor.apck")); !s.ok()) return s;
  if (absl::Status s = SaveState(); !s.ok()) return s;
  if (result->reason == StopReason::kCompleted)
    result->message = "completed " + std::to_string(progress_.completed) + " episodes";
  result->episodes = static_cast<int>(progress_.completed);
  result->best_return = progress_.best_return;
  result->final_average = progress_.average().value_or(0.0);
  if (absl::Status s = WriteSummary(*result); !s.ok()) return s;
  spdlog::info("{}: best return {:.4f} (episode {}), final average {:.4f}, {:.1f} s wall, "
               "{:.0f} env steps/s, {} updates",
               result->message, progress_.best_return, progress_.best_episode, result->final_average, Now(),
               Now() > 0 ? progress_.env_steps / Now() : 0.0, progress_.updates_done);
  return absl::OkStatus();
}

absl::Status Run::Resume() {
  if (absl::Status s = LoadRunState(Out("state.apck"), &agent_, &replay_, &replay_rng_, &progress_); !s.ok())
    return s;
  abandoned_before_ = progress_.abandoned;
  wall_offset_ = progress_.wall_s;
  // A best found after the checkpoint belongs to episodes that run again.
  if (progress_.best_episode >= 0 && !progress_.best_actor.weights.empty()) {
    nn::Mlp best = agent_.actor();
    best.params() = progress_.best_actor;
    if (absl::Status s = PolicyOf(std::move(best), progress_.best_info).Save(Out("best_actor.apck")); !s.ok())
      return s;
  }
  spdlog::info("resumed from {}: {} episodes done, {} transitions in replay, {} updates", Out("state.apck"),
               progress_.completed, replay_.size(), agent_.updates());
  return absl::OkStatus();
}

v1::EpisodeOptions Run::NextEpisodeOptions(int slot) {
  EpisodeStart& s = starts_[slot];
  s.index = progress_.next_index++;
  s.seed = EpisodeSeed(c_.seed, s.index);
  v1::EpisodeOptions options = setup_.episode_options;
  options.set_seed(s.seed);
  return options;
}

absl::Status Run::StartEpisode(int slot, const v1::EpisodeResult& r) {
  if (r.observation_size() != setup_.observation_size)
    return absl::InternalError("env server sent an observation of " + std::to_string(r.observation_size()) +
                               " values, expected " + std::to_string(setup_.observation_size));
  EpisodeStart& s = starts_[slot];
  s.alpha0_deg = r.options().alpha0_deg();
  s.mach0 = r.options().mach0();
  s.h0_m = r.options().h0_m();
  noise_[slot] = ddpg::ExplorationNoise(c_.noise_type, setup_.action_size, c_.noise, util::Mix64(s.seed ^ 0x0e0e));
  FullStateFeatures(r.state(), features_.data());
  episodes_[slot].Start(s, {r.observation().data(), static_cast<size_t>(r.observation_size())}, features_);
  return absl::OkStatus();
}

bool Run::Act() {
  const std::vector<int> live = fleet_->LiveSlots();
  if (live.empty()) return false;
  nn::MatrixF obs(setup_.observation_size, static_cast<int>(live.size()));
  for (size_t j = 0; j < live.size(); ++j)
    for (int i = 0; i < setup_.observation_size; ++i) obs(i, j) = episodes_[live[j]].observation()[i];
  const nn::MatrixF& u = agent_.Act(obs);
  const std::vector<double> sigma = Sigma();
  std::vector<float> decision(setup_.action_size);
  for (size_t j = 0; j < live.size(); ++j) {
    EpisodeTracker& e = episodes_[live[j]];
    if (!e.deciding()) continue;  // holding the last decision (action repeat)
    noise_[live[j]].set_sigma(sigma);
    const std::vector<double>& x = noise_[live[j]].Sample();
    for (int i = 0; i < setup_.action_size; ++i)
      decision[i] = static_cast<float>(std::clamp(static_cast<double>(u(i, j)) + x[i], -1.0, 1.0));
    e.Decide(decision);
  }
  std::vector<double> action(setup_.action_size);
  fleet_->SendSteps([&](int slot, google::protobuf::RepeatedField<double>* out) {
    for (int i = 0; i < setup_.action_size; ++i) {
      action[i] = setup_.action_map.Map(i, episodes_[slot].u()[i]);
      out->Add(action[i]);
    }
    episodes_[slot].Sent(action);
  });
  return true;
}

absl::StatusOr<bool> Run::Observe(int slot, const v1::EpisodeResult& r, int64_t* added) {
  if (r.observation_size() != setup_.observation_size)
    return absl::InternalError("env server sent an observation of " + std::to_string(r.observation_size()) +
                               " values, expected " + std::to_string(setup_.observation_size));
  FullStateFeatures(r.state(), features_.data());
  const StepOutcome out =
      episodes_[slot].Step({{r.observation().data(), static_cast<size_t>(r.observation_size())}, features_,
                            r.reward(), r.terminated(), r.truncated()});
  ++progress_.env_steps;
  ++*added;
  for (const Transition& t : out.transitions)
    replay_.Add(t.observation.data(), t.critic_observation.data(), t.action.data(), t.reward, t.discount,
                t.next_observation.data(), t.next_critic_observation.data(), t.done);
  if (!out.finished) return false;
  if (absl::Status s = Finish(*out.finished); !s.ok()) return s;
  return true;
}

absl::Status Run::Finish(const FinishedEpisode& f) {
  ++progress_.completed;
  if (f.diverged) ++progress_.diverged;
  progress_.AddReturn(f.ret, c_.average_window);
  const EpisodeRow row{progress_.completed, f.ret,   *progress_.average(), f.steps,
                       Now(),               Sigma()[0], f.diverged,       f.start.seed,
                       f.start.alpha0_deg,  f.start.mach0, f.start.h0_m,  f.mean_action};
  if (absl::Status s = log_->Append(row); !s.ok()) return s;
  if (f.ret > progress_.best_return) {
    progress_.best_return = f.ret;
    progress_.best_episode = progress_.completed;
    progress_.best_info = Info("best");
    progress_.best_info["return"] = f.ret;
    progress_.best_actor = agent_.actor().params();
    if (absl::Status s = PolicyOf(agent_.actor(), progress_.best_info).Save(Out("best_actor.apck")); !s.ok())
      return s;
  }
  if (progress_.completed % c_.snapshot_every == 0) {
    const std::string name = "actors/actor_" + std::to_string(progress_.completed) + ".apck";
    if (absl::Status s = PolicyOf(agent_.actor(), Info("snapshot")).Save(Out(name)); !s.ok()) return s;
  }
  if (progress_.completed % c_.checkpoint_every == 0) return SaveState();
  return absl::OkStatus();
}

void Run::Update(int64_t n) {
  const auto t0 = Clock::now();
  if (replay_.size() >= c_.batch_size && progress_.env_steps >= c_.warmup_steps) {
    for (int64_t i = 0; i < n; ++i) {
      if (replay_.prioritised()) {
        // beta reaches 1 at the run's planned updates (run_setup's, the learning-rate schedule's
        // horizon; fewer are done if episodes diverge early).
        const double beta = ddpg::AnnealedBeta(c_.prioritised_replay.beta0, agent_.updates(),
                                               setup_.agent.learning_rate_schedule.horizon_updates);
        replay_.SamplePrioritised(c_.batch_size, beta, replay_rng_, &batch_);
      } else {
        replay_.Sample(c_.batch_size, replay_rng_, &batch_);
      }
      agent_.Update(batch_, agent_.updates() >= c_.critic_warmup_updates);
      if (replay_.prioritised()) replay_.UpdatePriorities(batch_, agent_.td_error());
      ++progress_.updates_done;
    }
  }
  t_update_ += Seconds(t0, Clock::now());
}

absl::Status Run::SaveState() {
  const auto t0 = Clock::now();
  progress_.wall_s = Now();
  progress_.abandoned = abandoned_before_ + fleet_->abandoned();
  log_->Sync();
  nlohmann::json info = Info("state");
  info.erase("seed");
  const absl::Status s = SaveRunState(Out("state.apck"), PolicyOf(agent_.actor(), std::move(info)), agent_,
                                      c_.save_replay ? &replay_ : nullptr, replay_rng_, progress_,
                                      ddpg::ConfigToYaml(c_));
  t_io_ += Seconds(t0, Clock::now());
  return s;
}

absl::Status Run::WriteSummary(const TrainResult& r) {
  const double wall = Now();
  const auto average = progress_.average();
  return log_->WriteSummary({
      {"config", c_.name},
      {"seed", c_.seed},
      {"targets", o_.targets},
      {"layout", {{"workers_per_target", c_.workers_per_target}, {"episodes_per_worker", c_.episodes_per_worker}}},
      {"decision_interval", c_.action_repeat},
      {"stop_reason", StopReasonName(r.reason)},
      {"message", r.message},
      {"episodes", progress_.completed},
      {"episodes_requested", c_.episodes},
      {"episodes_diverged", progress_.diverged},
      {"episodes_abandoned", abandoned_before_ + fleet_->abandoned()},
      {"reconnects", fleet_->reconnects()},
      {"best_return", std::isfinite(progress_.best_return) ? nlohmann::json(progress_.best_return) : nlohmann::json()},
      {"best_episode", progress_.best_episode},
      {"final_average", average ? nlohmann::json(*average) : nlohmann::json()},
      {"env_steps", progress_.env_steps},
      {"updates", progress_.updates_done},
      {"wall_s", wall},
      {"env_steps_per_s", wall > 0 ? progress_.env_steps / wall : 0.0},
      {"updates_per_s", t_update_ > 0 ? progress_.updates_done / t_update_ : 0.0},
      {"time_s", {{"act", t_act_}, {"update", t_update_}, {"wait_env", t_wait_}, {"reset", t_reset_}, {"checkpoint_io", t_io_}}},
      {"final_sigma", Sigma()},
  });
}

absl::StatusOr<std::unique_ptr<Trainer>> Trainer::Create(const ddpg::TrainerConfig& config,
                                                         const TrainerOptions& options) {
  if (options.targets.empty()) return absl::InvalidArgumentError("--target: at least one env server is needed");
  if (absl::Status s = PrepareOutputDirectory(options); !s.ok()) return s;
  auto fleet = std::make_unique<EnvFleet>(FleetOptions{options.targets, options.security,
                                                       config.workers_per_target, config.episodes_per_worker});
  if (absl::Status s = fleet->Connect(std::chrono::milliseconds(3000)); !s.ok()) return s;
  // The contract comes from the server; the server checks the run's options itself.
  absl::StatusOr<v1::GetSpecResponse> spec = FetchSpec(*fleet->AnySession());
  if (!spec.ok()) return spec.status();
  absl::StatusOr<RunSetup> setup = ResolveRunSetup(config, *spec);
  if (!setup.ok()) return setup.status();
  v1::EpisodeOptions checked = setup->episode_options;
  checked.set_seed(EpisodeSeed(config.seed, 0));
  if (absl::Status s = CheckEpisodeOptions(*fleet->AnySession(), checked); !s.ok()) return s;
  return std::unique_ptr<Trainer>(
      new Trainer(std::make_unique<class Run>(config, options, *std::move(setup), std::move(fleet))));
}

Trainer::Trainer(std::unique_ptr<class Run> run) : run_(std::move(run)) {}
Trainer::~Trainer() = default;

absl::StatusOr<TrainResult> Trainer::Run() {
  g_stop.store(false);
  return run_->Execute();
}

void RequestStop() { g_stop.store(true); }

}  // namespace aeropilot::trainer
