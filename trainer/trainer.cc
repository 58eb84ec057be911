#include "trainer/trainer.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/ou_noise.h"
#include "trainer/ddpg/replay_buffer.h"
#include "trainer/env_session.h"
#include "nn/policy.h"
#include "trainer/state_features.h"
#include "util/splitmix64.h"

namespace aeropilot::trainer {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
std::atomic<bool> g_stop{false};

void Check(const absl::Status& s) {
  if (!s.ok()) throw std::runtime_error(std::string(s.message()));
}

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Decorrelated per-episode seeds from (run seed, episode index).
using util::Mix64;
constexpr auto Mix = Mix64;
uint64_t EpisodeSeed(uint64_t run_seed, int64_t index) {
  return Mix(Mix(run_seed) ^ static_cast<uint64_t>(index));
}

struct Slot {
  uint64_t episode_id = 0;  // the server's id; 0 before the first reset on a stream
  bool live = false;
  bool needs_reset = false;
  int64_t index = -1;
  uint64_t seed = 0;
  double alpha0_deg = 0, mach0 = 0, h0_m = 0;
  std::vector<double> obs;
  std::vector<float> obs_n, critic, u;
  // Action repeat: the decision's inputs and the discounted reward since it.
  std::vector<float> decision_obs, decision_critic;
  double decision_reward = 0.0, decision_discount = 1.0;
  int since_decision = 0;
  std::vector<double> action_sum;
  double ret = 0.0;
  int steps = 0;
  double start_s = 0.0;
  ddpg::OuNoise noise;
};

struct Worker {
  std::unique_ptr<EnvSession> session;
  std::vector<Slot> slots;
  bool up = false;
  bool sent = false;
  Clock::time_point retry_at;
  double backoff_s = 0.5;
};

struct EpisodeRow {
  int64_t episode;
  double ret, average;
  int steps;
  double wall_s, sigma;
  bool diverged;
  uint64_t seed;
  double alpha0_deg, mach0, h0_m;
  std::vector<double> mean_action;
};

class Run {
 public:
  Run(const ddpg::TrainerConfig& c, const TrainerOptions& o)
      : c_(c),
        o_(o),
        normaliser_(c.Normaliser()),
        map_(c.ActionMap()),
        agent_(AgentOptionsWithWarmStart(c, map_), c.seed),
        replay_(std::min<int64_t>(c.replay_capacity,
                                  static_cast<int64_t>(c.episodes) * c.env.max_steps + 1),
                c.ObservationSize(), c.CriticObservationSize(), c.ActionSize()),
        replay_rng_(Mix(c.seed ^ 0x5eed)) {}

  TrainResult Execute();

 private:
  static ddpg::AgentOptions AgentOptionsWithWarmStart(const ddpg::TrainerConfig& c,
                                                      const nn::ActionMap& map) {
    ddpg::AgentOptions a = c.agent;
    // One transition spans action_repeat control steps.
    a.gamma = std::pow(c.agent.gamma, c.action_repeat);
    if (!c.initial_gains.empty()) {
      a.initial_u.clear();
      for (int i = 0; i < map.size(); ++i) a.initial_u.push_back(map.Unmap(i, c.initial_gains[i]));
    }
    return a;
  }
  double Now() const { return Seconds(start_, Clock::now()) + wall_offset_; }
  std::vector<double> CurrentSigma() const {
    std::vector<double> s(c_.ActionSize());
    const double f = std::pow(1.0 - c_.noise.sigma_decay, static_cast<double>(env_steps_));
    for (int i = 0; i < c_.ActionSize(); ++i) {
      const double s0 = c_.noise.sigma.size() == 1 ? c_.noise.sigma[0] : c_.noise.sigma[i];
      s[i] = std::max(s0 * f, c_.noise.sigma_min);
    }
    return s;
  }
  nn::Policy CurrentPolicy(nlohmann::json info) const { return PolicyOf(agent_.actor(), std::move(info)); }
  nn::Policy PolicyOf(nn::Mlp actor, nlohmann::json info) const {
    return nn::Policy::Create(normaliser_, std::move(actor), map_,
                              c_.env.action_mode == "fin" ? nn::ActionMode::kFin : nn::ActionMode::kGains,
                              c_.action_repeat, std::move(info))
        .value();
  }

  void ConnectAll();
  bool Reconnect(Worker& w, std::chrono::milliseconds timeout);
  void WorkerDown(Worker& w);
  // The worker's episodes are gone with its old stream: running ones count
  // as abandoned, reserved ones are released, every slot is idle again.
  void DropSlots(Worker& w);
  // Marks the worker down until its next retry, doubling the wait (to 10 s).
  void BackOff(Worker& w);
  bool ResetSlots(Worker& w);
  void StartEpisode(Slot& s, const v1::EpisodeResult& r);
  void Observe(Slot& s, const v1::EpisodeResult& r);
  void Finish(Slot& s, bool diverged);
  // Marks an idle slot for a new episode if the episode budget allows.
  void Reserve(Slot& s);
  void RunUpdates(int64_t n);
  void SaveState();
  void LoadState();
  void AppendCsv(const EpisodeRow& row);
  void Progress(bool force);
  void WriteSummary(const TrainResult& r);
  // Opens episodes.csv: a fresh file, or on resume the rows up to the
  // checkpoint, rewritten atomically (a kill mid-way leaves the old file).
  void OpenCsv(bool keep_rows);
  // Makes the rows appended so far durable (before a state names them).
  void SyncCsv();
  // Rewrites best_actor.apck from the state's copy (if it has one): a best
  // found after the checkpoint belongs to episodes that are run again.
  void RestoreBestActor(const nn::TensorArchive& state);

  ddpg::TrainerConfig c_;
  TrainerOptions o_;
  nn::ObservationNormaliser normaliser_;
  nn::ActionMap map_;
  ddpg::Agent agent_;
  ddpg::ReplayBuffer replay_;
  std::mt19937_64 replay_rng_;
  ddpg::Batch batch_;
  std::vector<Worker> workers_;

  int64_t reconnects_ = 0;
  int64_t completed_ = 0, in_flight_ = 0, reserved_ = 0, next_index_ = 0, abandoned_ = 0, diverged_ = 0;
  int64_t env_steps_ = 0, updates_done_ = 0;
  double pending_updates_ = 0.0;
  double best_return_ = -std::numeric_limits<double>::infinity();
  int64_t best_episode_ = -1;
  nn::Parameters best_params_;  // the actor of best_actor.apck, kept for the state
  nlohmann::json best_info_;
  std::deque<double> window_;
  double window_sum_ = 0.0;
  Clock::time_point start_ = Clock::now();
  double wall_offset_ = 0.0;
  double last_progress_ = -1.0;
  int64_t last_progress_steps_ = 0;
  double t_act_ = 0, t_update_ = 0, t_wait_ = 0, t_reset_ = 0, t_io_ = 0;
  std::ofstream csv_;
};

void Run::ConnectAll() {
  for (const auto& target : o_.targets) {
    for (int k = 0; k < c_.workers_per_target; ++k) {
      Worker w;
      w.session = std::make_unique<EnvSession>(target, o_.security);
      w.slots.resize(c_.episodes_per_worker);
      workers_.push_back(std::move(w));
    }
  }
  int up = 0;
  for (auto& w : workers_) {
    if (Reconnect(w, std::chrono::milliseconds(3000))) ++up;
    else spdlog::warn("{}: {}", w.session->target(), w.session->last_error());
  }
  if (up == 0) throw std::runtime_error("no env server reachable (" + workers_[0].session->last_error() + ")");
}

bool Run::Reconnect(Worker& w, std::chrono::milliseconds timeout) {
  if (!w.session->Open(timeout)) {
    BackOff(w);
    return false;
  }
  w.up = true;
  w.backoff_s = 0.5;
  DropSlots(w);
  return true;
}

void Run::WorkerDown(Worker& w) {
  int running = 0;
  for (const auto& s : w.slots) running += s.live ? 1 : 0;
  spdlog::warn("lost {}: {}; its {} running episodes are dropped, retrying with backoff",
               w.session->target(), w.session->last_error(), running);
  DropSlots(w);
  w.session->Close();
  BackOff(w);
}

void Run::DropSlots(Worker& w) {
  for (auto& s : w.slots) {
    if (s.live) {
      --in_flight_;
      ++abandoned_;
    }
    if (s.needs_reset) --reserved_;
    s.live = false;
    s.needs_reset = false;
    s.episode_id = 0;
  }
}

void Run::BackOff(Worker& w) {
  w.up = false;
  w.retry_at = Clock::now() + std::chrono::milliseconds(static_cast<int>(w.backoff_s * 1000));
  w.backoff_s = std::min(2.0 * w.backoff_s, 10.0);
}

bool Run::ResetSlots(Worker& w) {
  v1::SessionRequest req;
  auto* reset = req.mutable_reset();
  std::vector<Slot*> order;
  for (auto& s : w.slots) {
    if (!s.needs_reset) continue;
    s.index = next_index_++;
    s.seed = EpisodeSeed(c_.seed, s.index);
    auto* item = reset->add_episodes();
    item->set_episode_id(s.episode_id);
    auto* opt = item->mutable_options();
    opt->set_seed(s.seed);
    opt->set_reward(c_.env.reward == "unshaped" ? v1::REWARD_VARIANT_UNSHAPED : v1::REWARD_VARIANT_SHAPED);
    opt->set_action_mode(c_.env.action_mode == "fin" ? v1::ACTION_MODE_FIN : v1::ACTION_MODE_GAINS);
    opt->set_substeps(c_.env.substeps);
    opt->set_max_steps(c_.env.max_steps);
    opt->set_command_mps2(c_.env.command_mps2);
    if (c_.env.initial == "fixed") {
      opt->set_alpha0_deg(c_.env.alpha0_deg);
      opt->set_mach0(c_.env.mach0);
      opt->set_h0_m(c_.env.h0_m);
    }
    order.push_back(&s);
  }
  if (order.empty()) return true;
  v1::SessionResponse resp;
  if (!w.session->Call(&req, &resp)) {
    if (w.session->is_open())  // an in-band error is a bug in our request: stop loudly
      throw std::runtime_error("env server rejected a reset: " + w.session->last_error());
    return false;
  }
  if (resp.reset().episodes_size() != static_cast<int>(order.size()))
    throw std::runtime_error("env server answered a reset of " + std::to_string(order.size()) +
                             " episodes with " + std::to_string(resp.reset().episodes_size()));
  for (size_t i = 0; i < order.size(); ++i) StartEpisode(*order[i], resp.reset().episodes(i));
  return true;
}

void Run::StartEpisode(Slot& s, const v1::EpisodeResult& r) {
  s.episode_id = r.episode_id();
  s.live = true;
  if (s.needs_reset) --reserved_;
  s.needs_reset = false;
  ++in_flight_;
  s.ret = 0.0;
  s.steps = 0;
  s.since_decision = 0;
  s.start_s = Now();
  s.alpha0_deg = r.options().alpha0_deg();
  s.mach0 = r.options().mach0();
  s.h0_m = r.options().h0_m();
  s.action_sum.assign(c_.ActionSize(), 0.0);
  s.noise = ddpg::OuNoise(c_.ActionSize(), c_.noise, Mix(s.seed ^ 0x0e0e));
  s.obs_n.resize(c_.ObservationSize());
  s.critic.resize(c_.CriticObservationSize());
  s.u.resize(c_.ActionSize());
  Observe(s, r);
}

// Normalised observation and critic features of a result into the slot.
void Run::Observe(Slot& s, const v1::EpisodeResult& r) {
  const int n = c_.ObservationSize();
  if (r.observation_size() != n)
    throw std::runtime_error("env server sent an observation of " + std::to_string(r.observation_size()) +
                             " values, expected " + std::to_string(n));
  s.obs.assign(r.observation().begin(), r.observation().end());
  for (int i = 0; i < n; ++i) {
    const double v = normaliser_.Apply(i, s.obs[i]);
    s.obs_n[i] = std::isfinite(v) ? static_cast<float>(std::fmax(-1e6, std::fmin(1e6, v))) : 0.0f;
  }
  if (c_.critic_observation == "full_state") FullStateFeatures(r.state(), s.critic.data());
  else s.critic = s.obs_n;
}

void Run::Finish(Slot& s, bool diverged) {
  s.live = false;
  --in_flight_;
  ++completed_;
  if (diverged) ++diverged_;
  window_.push_back(s.ret);
  window_sum_ += s.ret;
  if (static_cast<int>(window_.size()) > c_.average_window) {
    window_sum_ -= window_.front();
    window_.pop_front();
  }
  EpisodeRow row{completed_, s.ret, window_sum_ / window_.size(), s.steps, Now(), CurrentSigma()[0],
                 diverged, s.seed, s.alpha0_deg, s.mach0, s.h0_m, {}};
  for (double a : s.action_sum) row.mean_action.push_back(a / std::max(1, s.steps));
  AppendCsv(row);
  if (s.ret > best_return_) {
    best_return_ = s.ret;
    best_episode_ = completed_;
    best_info_ = {{"trainer", "aeropilot-train"}, {"config", c_.name}, {"seed", c_.seed},
                  {"episode", completed_}, {"return", s.ret}, {"which", "best"}};
    best_params_ = agent_.actor().params();
    Check(CurrentPolicy(best_info_).Save((fs::path(o_.out_dir) / "best_actor.apck").string()));
  }
  if (completed_ % c_.snapshot_every == 0)
    Check(CurrentPolicy({{"trainer", "aeropilot-train"}, {"config", c_.name}, {"seed", c_.seed},
                   {"episode", completed_}, {"which", "snapshot"}})
        .Save((fs::path(o_.out_dir) / "actors" / ("actor_" + std::to_string(completed_) + ".apck")).string()));
  if (completed_ % c_.checkpoint_every == 0) SaveState();
  Reserve(s);
}

void Run::Reserve(Slot& s) {
  if (s.needs_reset || completed_ + in_flight_ + reserved_ >= c_.episodes) return;
  s.needs_reset = true;
  ++reserved_;
}

void Run::RunUpdates(int64_t n) {
  if (replay_.size() < c_.batch_size || env_steps_ < c_.warmup_steps) return;
  for (int64_t i = 0; i < n; ++i) {
    replay_.Sample(c_.batch_size, replay_rng_, &batch_);
    agent_.Update(batch_, agent_.updates() >= c_.critic_warmup_updates);
    ++updates_done_;
  }
}

void Run::AppendCsv(const EpisodeRow& r) {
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
}

void Run::SaveState() {
  const auto t0 = Clock::now();
  nn::TensorArchive archive;
  archive.metadata()["kind"] = "aeropilot.trainer_state";
  CurrentPolicy({{"trainer", "aeropilot-train"}, {"config", c_.name}, {"episode", completed_},
                 {"which", "state"}})
      .AddTo(&archive);
  agent_.AddTo(&archive);
  if (c_.save_replay) replay_.AddTo(&archive);
  if (best_episode_ >= 0) archive.AddParameters("best_actor/", best_params_);
  archive.metadata()["state"] = {
      {"completed", completed_},       {"next_index", next_index_},
      {"env_steps", env_steps_},       {"updates_done", updates_done_},
      {"diverged", diverged_},         {"abandoned", abandoned_},
      {"best_return", best_return_},   {"best_episode", best_episode_},
      {"window", std::vector<double>(window_.begin(), window_.end())},
      {"wall_s", Now()},               {"replay_rng", [&] {
         std::ostringstream s;
         s << replay_rng_;
         return s.str();
       }()},
      {"replay_saved", c_.save_replay}, {"config", ddpg::ConfigToYaml(c_)},
      {"best_info", best_info_}};
  SyncCsv();
  Check(archive.Save((fs::path(o_.out_dir) / "state.apck").string()));
  t_io_ += Seconds(t0, Clock::now());
}

void Run::LoadState() {
  const std::string path = (fs::path(o_.out_dir) / "state.apck").string();
  absl::StatusOr<nn::TensorArchive> loaded = nn::TensorArchive::Load(path);
  if (!loaded.ok()) throw std::runtime_error(std::string(loaded.status().message()));
  const nn::TensorArchive& archive = *loaded;
  if (archive.metadata().value("kind", "") != "aeropilot.trainer_state")
    throw std::runtime_error(path + ": not a trainer state");
  Check(agent_.ReadFrom(archive));
  const nlohmann::json& st = archive.metadata().at("state");
  if (st.value("replay_saved", false)) Check(replay_.ReadFrom(archive));
  completed_ = st.at("completed").get<int64_t>();
  next_index_ = st.at("next_index").get<int64_t>();
  env_steps_ = st.at("env_steps").get<int64_t>();
  updates_done_ = st.at("updates_done").get<int64_t>();
  diverged_ = st.at("diverged").get<int64_t>();
  abandoned_ = st.at("abandoned").get<int64_t>();
  best_return_ = st.at("best_return").is_number() ? st.at("best_return").get<double>()
                                                  : -std::numeric_limits<double>::infinity();
  best_episode_ = st.at("best_episode").get<int64_t>();
  for (double r : st.at("window").get<std::vector<double>>()) {
    window_.push_back(r);
    window_sum_ += r;
  }
  wall_offset_ = st.at("wall_s").get<double>();
  std::istringstream rs(st.at("replay_rng").get<std::string>());
  rs >> replay_rng_;
  RestoreBestActor(archive);
  spdlog::info("resumed from {}: {} episodes done, {} transitions in replay, {} updates", path,
               completed_, replay_.size(), agent_.updates());
}

void Run::Progress(bool force) {
  const double now = Now();
  if (!force && now - last_progress_ < 1.0) return;
  const double dt = last_progress_ < 0 ? now : now - last_progress_;
  const double sps = dt > 0 ? (env_steps_ - last_progress_steps_) / dt : 0.0;
  last_progress_ = now;
  last_progress_steps_ = env_steps_;
  if (!o_.progress) return;
  const double remaining_steps =
      static_cast<double>(c_.episodes - completed_) * c_.env.max_steps - in_flight_ * c_.env.max_steps / 2.0;
  const double eta = sps > 0 ? std::max(0.0, remaining_steps) / sps : 0.0;
  std::printf("episode %lld/%d | avg(%d) %.4g | best %.4g | %.0f steps/s | sigma %.3g | ETA %.0f s\n",
              static_cast<long long>(completed_), c_.episodes, c_.average_window,
              window_.empty() ? 0.0 : window_sum_ / window_.size(),
              std::isfinite(best_return_) ? best_return_ : 0.0, sps, CurrentSigma()[0], eta);
  std::fflush(stdout);
}

void Run::WriteSummary(const TrainResult& r) {
  const double wall = Now();
  nlohmann::json j = {
      {"config", c_.name},
      {"seed", c_.seed},
      {"targets", o_.targets},
      {"layout", {{"workers_per_target", c_.workers_per_target}, {"episodes_per_worker", c_.episodes_per_worker}}},
      {"stop_reason", r.reason == StopReason::kCompleted   ? "completed"
                      : r.reason == StopReason::kTimeLimit ? "time_limit"
                      : r.reason == StopReason::kServerLost ? "server_lost"
                                                            : "interrupted"},
      {"message", r.message},
      {"episodes", completed_},
      {"episodes_requested", c_.episodes},
      {"episodes_diverged", diverged_},
      {"episodes_abandoned", abandoned_},
      {"reconnects", reconnects_},
      {"best_return", std::isfinite(best_return_) ? nlohmann::json(best_return_) : nlohmann::json()},
      {"best_episode", best_episode_},
      {"final_average", window_.empty() ? nlohmann::json() : nlohmann::json(window_sum_ / window_.size())},
      {"env_steps", env_steps_},
      {"updates", updates_done_},
      {"wall_s", wall},
      {"env_steps_per_s", wall > 0 ? env_steps_ / wall : 0.0},
      {"updates_per_s", t_update_ > 0 ? updates_done_ / t_update_ : 0.0},
      {"time_s", {{"act", t_act_}, {"update", t_update_}, {"wait_env", t_wait_}, {"reset", t_reset_}, {"checkpoint_io", t_io_}}},
      {"final_sigma", CurrentSigma()},
  };
  Check(nn::WriteFileAtomically((fs::path(o_.out_dir) / "summary.json").string(), j.dump(2) + "\n"));
}

void Run::RestoreBestActor(const nn::TensorArchive& state) {
  if (best_episode_ < 0 || !state.Has("best_actor/w0")) return;  // none yet, or an older state
  nn::Mlp best = agent_.actor();
  Check(state.ReadParameters("best_actor/", &best.params()));
  best_params_ = best.params();
  best_info_ = state.metadata().at("state").value("best_info", nlohmann::json::object());
  Check(PolicyOf(std::move(best), best_info_).Save((fs::path(o_.out_dir) / "best_actor.apck").string()));
}

void Run::OpenCsv(bool keep_rows) {
  const std::string path = (fs::path(o_.out_dir) / "episodes.csv").string();
  std::string kept;
  if (keep_rows) {
    // The header and the rows of the episodes the state counts; later rows
    // (and a row torn by a kill) are dropped: those episodes run again.
    std::ifstream in(path);
    int64_t n = 0;
    for (std::string line; n <= completed_ && std::getline(in, line) && !in.eof(); ++n) kept += line + "\n";
    if (n <= completed_ && completed_ > 0)
      throw std::runtime_error(path + ": holds " + std::to_string(std::max<int64_t>(0, n - 1)) +
                               " complete rows, the state counts " + std::to_string(completed_) + " episodes");
  }
  if (kept.empty()) {
    std::ostringstream header;
    header << "episode,return,average,steps,wall_s,sigma,diverged,seed,alpha0_deg,mach0,h0_m";
    for (const auto& d : map_.dims()) header << ",mean_" << d.name;
    kept = header.str() + "\n";
  }
  Check(nn::WriteFileAtomically(path, kept));
  csv_.open(path, std::ios::app);
  if (!csv_) throw std::runtime_error("cannot append to '" + path + "'");
}

void Run::SyncCsv() {
  csv_.flush();
  // fsync through a second descriptor: the ofstream does not expose its own.
  const int fd = ::open((fs::path(o_.out_dir) / "episodes.csv").c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

TrainResult Run::Execute() {
  fs::create_directories(fs::path(o_.out_dir) / "actors");
  // Temporary files of writes a kill interrupted.
  for (const auto& dir : {fs::path(o_.out_dir), fs::path(o_.out_dir) / "actors"})
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == nn::kTemporaryFileSuffix) fs::remove(entry.path());
  const bool have_state = fs::exists(fs::path(o_.out_dir) / "state.apck");
  if (o_.resume && have_state) {
    LoadState();
  } else if (o_.resume) {
    // Killed before its first checkpoint: nothing to continue from.
    spdlog::warn("{}: no state.apck (the run stopped before its first checkpoint); starting at episode 0",
                 o_.out_dir);
  }
  // No best episode yet (a fresh start, or a state saved before one): a
  // best_actor.apck on disk belongs to episodes this run does not count.
  if (best_episode_ < 0) fs::remove(fs::path(o_.out_dir) / "best_actor.apck");
  OpenCsv(o_.resume && have_state);
  Check(nn::WriteFileAtomically((fs::path(o_.out_dir) / "config.yaml").string(), ddpg::ConfigToYaml(c_)));
  ConnectAll();
  start_ = Clock::now();
  TrainResult result;
  Clock::time_point all_down_since{};
  bool all_down = false;
  const int A = c_.ActionSize(), O = c_.ObservationSize();
  nn::MatrixF obs_batch;
  std::vector<Slot*> live;
  std::vector<double> action(A);

  while (completed_ < c_.episodes) {
    if (g_stop.load()) {
      result.reason = StopReason::kInterrupted;
      result.message = "interrupted by a signal";
      break;
    }
    if (c_.max_wall_s > 0 && Seconds(start_, Clock::now()) >= c_.max_wall_s) {
      result.reason = StopReason::kTimeLimit;
      result.message = fmt::format("stopped at the time limit run.max_wall_s = {} s", c_.max_wall_s);
      break;
    }
    // Reconnect workers whose backoff expired; start episodes on fresh streams.
    bool any_up = false;
    for (auto& w : workers_) {
      if (!w.up && Clock::now() >= w.retry_at) {
        // Short attempts: the other workers keep training meanwhile.
        if (Reconnect(w, std::chrono::milliseconds(250))) {
          ++reconnects_;
          spdlog::info("reconnected to {}", w.session->target());
        }
      }
      if (w.up) {
        const auto t0 = Clock::now();
        for (auto& s : w.slots)
          if (!s.live && !s.needs_reset) Reserve(s);
        if (!ResetSlots(w)) WorkerDown(w);
        t_reset_ += Seconds(t0, Clock::now());
      }
      any_up = any_up || w.up;
    }
    if (!any_up) {
      if (!all_down) {
        all_down = true;
        all_down_since = Clock::now();
      }
      if (Seconds(all_down_since, Clock::now()) > c_.server_loss_timeout_s) {
        result.reason = StopReason::kServerLost;
        result.message = "no env server answered for " + std::to_string(c_.server_loss_timeout_s) +
                         " s (run.server_loss_timeout_s); stopped with a usable checkpoint";
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    all_down = false;

    // 1. Actions for every live episode, one actor pass.
    auto t0 = Clock::now();
    live.clear();
    for (auto& w : workers_)
      if (w.up)
        for (auto& s : w.slots)
          if (s.live) live.push_back(&s);
    if (live.empty()) continue;
    obs_batch.resize(O, static_cast<int>(live.size()));
    for (size_t j = 0; j < live.size(); ++j)
      for (int i = 0; i < O; ++i) obs_batch(i, j) = live[j]->obs_n[i];
    const nn::MatrixF& u = agent_.Act(obs_batch);
    const std::vector<double> sigma = CurrentSigma();
    for (size_t j = 0; j < live.size(); ++j) {
      Slot& s = *live[j];
      if (s.since_decision > 0) continue;  // holding the last decision (action repeat)
      s.decision_obs = s.obs_n;
      s.decision_critic = s.critic;
      s.decision_reward = 0.0;
      s.decision_discount = 1.0;
      s.noise.set_sigma(sigma);
      const std::vector<double>& x = s.noise.Sample();
      for (int i = 0; i < A; ++i)
        s.u[i] = static_cast<float>(std::clamp(static_cast<double>(u(i, j)) + x[i], -1.0, 1.0));
    }
    // 2. One Step message per worker.
    for (auto& w : workers_) {
      w.sent = false;
      if (!w.up) continue;
      v1::SessionRequest req;
      auto* step = req.mutable_step();
      for (auto& s : w.slots) {
        if (!s.live) continue;
        auto* item = step->add_steps();
        item->set_episode_id(s.episode_id);
        for (int i = 0; i < A; ++i) {
          action[i] = map_.Map(i, s.u[i]);
          item->add_action(action[i]);
          s.action_sum[i] += action[i];
        }
      }
      if (step->steps_size() == 0) continue;
      if (w.session->Send(&req)) w.sent = true;
      else WorkerDown(w);
    }
    t_act_ += Seconds(t0, Clock::now());
    // 3. Updates owed for the transitions of the last cycle, while the servers step.
    t0 = Clock::now();
    const int64_t n_updates = static_cast<int64_t>(pending_updates_);
    pending_updates_ -= static_cast<double>(n_updates);
    RunUpdates(n_updates);
    t_update_ += Seconds(t0, Clock::now());
    // 4. Results.
    t0 = Clock::now();
    int64_t added = 0;
    for (auto& w : workers_) {
      if (!w.sent) continue;
      v1::SessionResponse resp;
      if (!w.session->Receive(&resp)) {
        WorkerDown(w);
        continue;
      }
      if (resp.has_error())
        throw std::runtime_error("env server rejected a step: " + std::to_string(resp.error().code()) + ": " +
                                 resp.error().message());
      int k = 0;
      for (auto& s : w.slots) {
        if (!s.live) continue;
        const v1::EpisodeResult& r = resp.step().results(k++);
        Observe(s, r);
        ++s.steps;
        ++env_steps_;
        double reward = r.reward();
        const double alpha = r.state().alpha();
        bool diverged = r.terminated() || !std::isfinite(reward) || !std::isfinite(alpha) ||
                        std::abs(alpha) > c_.divergence_alpha_deg * std::numbers::pi / 180.0;
        for (double v : s.obs) diverged = diverged || !std::isfinite(v);
        // No step counts worse than the divergence penalty: without the clip a
        // blown-up step (fin rates of 1e4 rad/s) outweighs thousands of
        // ordinary ones in the critic's targets. Stable gains never reach it.
        const double floor = -c_.divergence_penalty_per_step;
        if (c_.divergence_penalty_per_step > 0 && std::isfinite(reward)) reward = std::max(reward, floor);
        const bool truncated = !diverged && (r.truncated() || s.steps >= c_.env.max_steps);
        if (diverged) {
          const int remaining = std::max(0, c_.env.max_steps - s.steps);
          reward = (std::isfinite(reward) ? reward : floor) + floor * remaining;
        }
        s.ret += reward;
        s.decision_reward += s.decision_discount * reward;
        s.decision_discount *= c_.agent.gamma;
        ++added;
        const bool done = diverged || (truncated && !c_.bootstrap_on_truncation);
        if (++s.since_decision >= c_.action_repeat || diverged || truncated) {
          replay_.Add(s.decision_obs.data(), s.decision_critic.data(), s.u.data(),
                      static_cast<float>(s.decision_reward), s.obs_n.data(), s.critic.data(), done);
          s.since_decision = 0;
        }
        if (diverged || truncated) Finish(s, diverged);
      }
    }
    t_wait_ += Seconds(t0, Clock::now());
    pending_updates_ += static_cast<double>(added) * c_.updates_per_step;
    Progress(false);
  }
  // Updates owed for the last transitions.
  {
    const auto t0 = Clock::now();
    RunUpdates(static_cast<int64_t>(pending_updates_));
    t_update_ += Seconds(t0, Clock::now());
  }
  for (auto& w : workers_) w.session->Close();
  Progress(true);
  Check(CurrentPolicy({{"trainer", "aeropilot-train"}, {"config", c_.name}, {"seed", c_.seed},
                 {"episode", completed_}, {"which", "final"}})
      .Save((fs::path(o_.out_dir) / "final_actor.apck").string()));
  SaveState();
  if (result.reason == StopReason::kCompleted) result.message = "completed " + std::to_string(completed_) + " episodes";
  result.episodes = static_cast<int>(completed_);
  result.best_return = best_return_;
  result.final_average = window_.empty() ? 0.0 : window_sum_ / window_.size();
  WriteSummary(result);
  spdlog::info("{}: best return {:.4f} (episode {}), final average {:.4f}, {:.1f} s wall, "
               "{:.0f} env steps/s, {} updates",
               result.message, best_return_, best_episode_, result.final_average, Now(),
               Now() > 0 ? env_steps_ / Now() : 0.0, updates_done_);
  return result;
}

}  // namespace

TrainResult Train(const ddpg::TrainerConfig& config, const TrainerOptions& options) {
  if (options.targets.empty()) throw std::runtime_error("--target: at least one env server is needed");
  if (options.out_dir.empty()) throw std::runtime_error("--out: an output directory is needed");
  g_stop.store(false);
  Run run(config, options);
  return run.Execute();
}

void RequestStop() { g_stop.store(true); }

}  // namespace aeropilot::trainer
