#include "trainer/ddpg/config.h"

#include <cmath>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

namespace aeropilot::ddpg {

namespace {

// Thrown inside this file only; ParseConfig and friends turn it into an
// absl::InvalidArgumentError at the boundary.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads the children of one mapping, remembering which keys were used so
// that unknown keys (typos) are reported with their path.
class Section {
 public:
  Section(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) throw ConfigError(Where("") + ": expected a mapping");
  }
  ~Section() noexcept(false) {
    if (std::uncaught_exceptions() > 0 || !node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (!used_.count(key)) throw ConfigError(Where(key) + ": unknown entry");
    }
  }
  std::string Where(const std::string& key) const {
    if (key.empty()) return path_.empty() ? "config" : path_;
    return path_.empty() ? key : path_ + "." + key;
  }
  YAML::Node Child(const std::string& key) {
    used_.insert(key);
    if (!node_ || node_.IsNull()) return YAML::Node();
    return node_[key];
  }
  template <typename T>
  void Read(const std::string& key, T* out) {
    YAML::Node v = Child(key);
    if (!v || v.IsNull()) return;
    try {
      if constexpr (std::is_same_v<T, std::vector<double>>) {
        if (v.IsScalar()) {  // one value where a list is allowed: a list of one
          *out = {v.as<double>()};
          return;
        }
      }
      *out = v.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(Where(key) + ": cannot read '" + Dump(v) + "' as the expected type");
    }
  }
  template <typename T>
  void Read(const std::string& key, T* out, T low, T high) {
    Read(key, out);
    if (!(*out >= low && *out <= high)) {
      std::ostringstream s;
      s << Where(key) << ": " << *out << " is outside [" << low << ", " << high << "]";
      throw ConfigError(s.str());
    }
  }
  // One of `choices` (name, value) by name.
  template <typename E>
  void ReadChoice(const std::string& key, E* out,
                  std::initializer_list<std::pair<const char*, E>> choices) {
    YAML::Node v = Child(key);
    if (!v || v.IsNull()) return;
    std::string name, list;
    if (v.IsScalar()) name = v.as<std::string>();
    for (const auto& [n, value] : choices) {
      if (v.IsScalar() && name == n) {
        *out = value;
        return;
      }
      list += (list.empty() ? "" : "|") + std::string(n);
    }
    throw ConfigError(Where(key) + ": '" + Dump(v) + "' is not one of " + list);
  }
  static std::string Dump(const YAML::Node& n) {
    YAML::Emitter e;
    e << YAML::Flow << n;
    return e.c_str();
  }

 private:
  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

constexpr double kInf = std::numeric_limits<double>::infinity();


TrainerConfig Parse(const YAML::Node& root) {
  TrainerConfig c;
  {
    Section top(root, "");
    top.Read("name", &c.name);
    top.Read("seed", &c.seed);
    top.Read("episodes", &c.episodes, 1, 10000000);
    {
      // The option values are the server's to check (trainer/run_setup.h).
      Section env(top.Child("env"), "env");
      env.ReadChoice("reward", &c.env.reward,
                     {{"shaped", RewardVariant::kShaped}, {"unshaped", RewardVariant::kUnshaped}});
      env.ReadChoice("action_mode", &c.env.action_mode,
                     {{"gains", nn::ActionMode::kGains}, {"fin", nn::ActionMode::kFin}});
      env.ReadChoice("initial", &c.env.initial,
                     {{"random", InitialState::kRandom}, {"fixed", InitialState::kFixed}});
      env.Read("alpha0_deg", &c.env.alpha0_deg);
      env.Read("mach0", &c.env.mach0);
      env.Read("h0_m", &c.env.h0_m);
      env.Read("command_mps2", &c.env.command_mps2);
      env.Read("substeps", &c.env.substeps);
      int max_steps = -1;
      env.Read("max_steps", &max_steps);
      if (max_steps != -1) c.env.max_steps = max_steps;
    }
    {
      Section par(top.Child("parallel"), "parallel");
      par.Read("episodes_per_worker", &c.episodes_per_worker, 1, 4096);
      par.Read("workers_per_target", &c.workers_per_target, 1, 64);
    }
    {
      Section obs(top.Child("observation"), "observation");
      obs.Read("normalise", &c.normalise);
      obs.Read("offset", &c.obs_offset);
      obs.Read("scale", &c.obs_scale);
      obs.ReadChoice("critic", &c.critic_observation,
                     {{"policy", CriticObservation::kPolicy},
                      {"full_state", CriticObservation::kFullState}});
    }
    {
      YAML::Node map = top.Child("action_map");
      if (map && map.IsScalar()) {
        const std::string name = map.as<std::string>();
        if (name == "paper") c.action_map = ActionMapKind::kPaper;
        else if (name == "sign_aware") c.action_map = ActionMapKind::kSignAware;
        else throw ConfigError("action_map: '" + name + "' is not paper|sign_aware or a list of dimensions");
      } else if (map && map.IsSequence()) {
        c.action_map = ActionMapKind::kCustom;
        for (size_t i = 0; i < map.size(); ++i) {
          Section d(map[i], "action_map[" + std::to_string(i) + "]");
          nn::ActionDimension dim;
          d.Read("name", &dim.name);
          d.Read("low", &dim.low);
          d.Read("high", &dim.high);
          d.ReadChoice("scale", &dim.scale,
                       {{"linear", nn::ActionScale::kLinear}, {"log", nn::ActionScale::kLog}});
          c.action_map_custom.push_back(dim);
        }
        absl::StatusOr<nn::ActionMap> checked = nn::ActionMap::Create(c.action_map_custom);
        if (!checked.ok()) throw ConfigError(std::string(checked.status().message()));
      } else if (map && !map.IsNull()) {
        throw ConfigError("action_map: expected a name or a list of dimensions");
      }
    }
    {
      Section net(top.Child("network"), "network");
      net.Read("actor_hidden", &c.agent.actor_hidden);
      net.Read("critic_hidden", &c.agent.critic_hidden);
      net.Read("actor_output_init_scale", &c.agent.actor_output_init_scale, 0.0, 10.0);
      net.Read("initial_gains", &c.initial_gains);
      net.Read("pretrain_table", &c.pretrain_table);
      net.Read("pretrain_steps", &c.pretrain_steps, 0, 10000000);
      net.Read("pretrain_learning_rate", &c.pretrain_learning_rate, 0.0, 1.0);
      for (int s : c.agent.actor_hidden)
        if (s <= 0) throw ConfigError("network.actor_hidden: sizes must be > 0");
      for (int s : c.agent.critic_hidden)
        if (s <= 0) throw ConfigError("network.critic_hidden: sizes must be > 0");
    }
    {
      Section ag(top.Child("agent"), "agent");
      ag.Read("gamma", &c.gamma, 0.0, 1.0);
      ag.Read("tau", &c.agent.tau, 1e-9, 1.0);
      ag.Read("actor_learning_rate", &c.agent.actor_adam.learning_rate, 0.0, 1.0);
      ag.Read("critic_learning_rate", &c.agent.critic_adam.learning_rate, 0.0, 1.0);
      ag.ReadChoice("learning_rate_schedule", &c.agent.learning_rate_schedule.kind,
                    {{"constant", LearningRateScheduleKind::kConstant},
                     {"linear", LearningRateScheduleKind::kLinear},
                     {"cosine", LearningRateScheduleKind::kCosine}});
      ag.Read("learning_rate_final_fraction", &c.agent.learning_rate_schedule.final_fraction, 0.0, 1.0);
      double l2 = 6e-3, clip = 1.0;
      ag.Read("l2", &l2, 0.0, 1.0);
      ag.Read("grad_clip_norm", &clip, 0.0, kInf);
      c.agent.actor_adam.l2 = c.agent.critic_adam.l2 = l2;
      c.agent.actor_adam.grad_clip_norm = c.agent.critic_adam.grad_clip_norm = clip;
      ag.Read("batch_size", &c.batch_size, 1, 65536);
      ag.Read("replay_capacity", &c.replay_capacity, int64_t{1}, int64_t{100000000});
      ag.Read("prioritised_replay", &c.prioritised_replay.enabled);
      ag.Read("priority_alpha", &c.prioritised_replay.alpha, 0.0, 10.0);
      ag.Read("priority_beta0", &c.prioritised_replay.beta0, 0.0, 1.0);
      ag.Read("priority_epsilon", &c.prioritised_replay.epsilon, 1e-12, 1.0);
      ag.Read("updates_per_step", &c.updates_per_step, 0.0, 64.0);
      ag.Read("action_repeat", &c.action_repeat, 1, 1000);
      ag.Read("n_step", &c.n_step, 1, 1000);
      ag.Read("warmup_steps", &c.warmup_steps, int64_t{0}, int64_t{1} << 40);
      ag.Read("critic_warmup_updates", &c.critic_warmup_updates, int64_t{0}, int64_t{1} << 40);
      ag.Read("twin_critics", &c.agent.twin_critics);
      ag.Read("target_noise", &c.agent.target_noise, 0.0, 2.0);
      ag.Read("target_noise_clip", &c.agent.target_noise_clip, 0.0, 2.0);
      ag.Read("actor_delay", &c.agent.actor_delay, 1, 1000);
    }
    {
      Section n(top.Child("noise"), "noise");
      n.ReadChoice("type", &c.noise_type, {{"ou", NoiseType::kOu}, {"gaussian", NoiseType::kGaussian}});
      n.Read("mean", &c.noise.mean);
      n.Read("theta", &c.noise.theta, 0.0, 1e6);
      n.Read("sigma", &c.noise.sigma);
      n.Read("sigma_decay", &c.noise.sigma_decay, 0.0, 0.999999);
      n.Read("sigma_min", &c.noise.sigma_min, 0.0, kInf);
      n.Read("dt", &c.noise.dt, 1e-9, 10.0);
      if (c.noise.sigma.empty()) throw ConfigError("noise.sigma: need at least one value");
      for (double s : c.noise.sigma)
        if (!(s >= 0.0 && std::isfinite(s))) throw ConfigError("noise.sigma: values must be >= 0");
    }
    {
      // Their bounds are the server's (alpha_limit_deg, reward_floor, diverged_step_reward).
      Section d(top.Child("divergence"), "divergence");
      d.Read("alpha_max_deg", &c.divergence_alpha_deg);
      d.Read("penalty_per_step", &c.divergence_penalty_per_step);
      d.Read("bootstrap_on_truncation", &c.bootstrap_on_truncation);
    }
    {
      Section ck(top.Child("checkpoint"), "checkpoint");
      ck.Read("every_episodes", &c.checkpoint_every, 1, 10000000);
      ck.Read("snapshot_every_episodes", &c.snapshot_every, 1, 10000000);
      ck.Read("save_replay", &c.save_replay);
    }
    {
      Section run(top.Child("run"), "run");
      run.Read("average_window", &c.average_window, 1, 100000);
      run.Read("max_wall_s", &c.max_wall_s, 0.0, kInf);
      run.Read("server_loss_timeout_s", &c.server_loss_timeout_s, 0.0, kInf);
    }
  }
  return c;
}

}  // namespace

std::string_view RewardVariantName(RewardVariant v) {
  return v == RewardVariant::kUnshaped ? "unshaped" : "shaped";
}
std::string_view CriticObservationName(CriticObservation v) {
  return v == CriticObservation::kFullState ? "full_state" : "policy";
}
std::string_view NoiseTypeName(NoiseType v) { return v == NoiseType::kGaussian ? "gaussian" : "ou"; }
std::string_view LearningRateScheduleName(LearningRateScheduleKind v) {
  switch (v) {
    case LearningRateScheduleKind::kLinear: return "linear";
    case LearningRateScheduleKind::kCosine: return "cosine";
    case LearningRateScheduleKind::kConstant: break;
  }
  return "constant";
}

absl::StatusOr<TrainerConfig> ParseConfig(const YAML::Node& root) {
  try {
    return Parse(root);
  } catch (const ConfigError& e) {
    return absl::InvalidArgumentError(e.what());
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(std::string("config: ") + e.what());
  }
}

absl::StatusOr<YAML::Node> LoadConfigFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return absl::NotFoundError("--config: cannot read '" + path + "'");
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError("config file '" + path + "': " + e.what());
  }
}

namespace {

void SetValue(YAML::Node& root, const std::string& path, const std::string& value) {
  std::vector<std::string> keys;
  std::stringstream s(path);
  for (std::string k; std::getline(s, k, '.');) {
    if (k.empty()) throw ConfigError("override '" + path + "': empty key");
    keys.push_back(k);
  }
  if (keys.empty()) throw ConfigError("override: empty path");
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": cannot parse '" + value + "'");
  }
  // Walk with explicit node copies (yaml-cpp nodes are handles).
  std::vector<YAML::Node> chain{root};
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    YAML::Node next = chain.back()[keys[i]];
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[keys[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[keys[i]];
    }
    if (!next.IsMap()) throw ConfigError(path + ": '" + keys[i] + "' is not a section");
    chain.push_back(next);
  }
  chain.back()[keys.back()] = parsed;
}

}  // namespace

absl::Status SetConfigValue(YAML::Node& root, const std::string& path, const std::string& value) {
  try {
    SetValue(root, path, value);
  } catch (const ConfigError& e) {
    return absl::InvalidArgumentError(e.what());
  }
  return absl::OkStatus();
}

std::string ConfigToYaml(const TrainerConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "seed" << YAML::Value << c.seed;
  e << YAML::Key << "episodes" << YAML::Value << c.episodes;
  e << YAML::Key << "env" << YAML::Value << YAML::BeginMap
    << YAML::Key << "reward" << YAML::Value << std::string(RewardVariantName(c.env.reward))
    << YAML::Key << "action_mode" << YAML::Value << std::string(nn::ActionModeName(c.env.action_mode))
    << YAML::Key << "initial" << YAML::Value << (c.env.initial == InitialState::kFixed ? "fixed" : "random")
    << YAML::Key << "alpha0_deg" << YAML::Value << c.env.alpha0_deg
    << YAML::Key << "mach0" << YAML::Value << c.env.mach0
    << YAML::Key << "h0_m" << YAML::Value << c.env.h0_m
    << YAML::Key << "command_mps2" << YAML::Value << c.env.command_mps2
    << YAML::Key << "substeps" << YAML::Value << c.env.substeps
    << YAML::Key << "max_steps" << YAML::Value;
  if (c.env.max_steps) e << *c.env.max_steps;
  else e << YAML::Null;
  e << YAML::EndMap;
  e << YAML::Key << "parallel" << YAML::Value << YAML::BeginMap
    << YAML::Key << "episodes_per_worker" << YAML::Value << c.episodes_per_worker
    << YAML::Key << "workers_per_target" << YAML::Value << c.workers_per_target << YAML::EndMap;
  e << YAML::Key << "observation" << YAML::Value << YAML::BeginMap
    << YAML::Key << "normalise" << YAML::Value << c.normalise
    << YAML::Key << "offset" << YAML::Value << YAML::Flow << c.obs_offset
    << YAML::Key << "scale" << YAML::Value << YAML::Flow << c.obs_scale
    << YAML::Key << "critic" << YAML::Value << std::string(CriticObservationName(c.critic_observation))
    << YAML::EndMap;
  e << YAML::Key << "action_map" << YAML::Value;
  if (c.action_map == ActionMapKind::kPaper) e << "paper";
  else if (c.action_map == ActionMapKind::kSignAware) e << "sign_aware";
  else e << YAML::BeginSeq;
  if (c.action_map == ActionMapKind::kCustom) {
  for (const auto& d : c.action_map_custom)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << d.name
      << YAML::Key << "low" << YAML::Value << d.low << YAML::Key << "high" << YAML::Value << d.high
      << YAML::Key << "scale" << YAML::Value
      << (d.scale == nn::ActionScale::kLog ? "log" : "linear") << YAML::EndMap;
  e << YAML::EndSeq;
  }
  e << YAML::Key << "network" << YAML::Value << YAML::BeginMap
    << YAML::Key << "actor_hidden" << YAML::Value << YAML::Flow << c.agent.actor_hidden
    << YAML::Key << "critic_hidden" << YAML::Value << YAML::Flow << c.agent.critic_hidden
    << YAML::Key << "actor_output_init_scale" << YAML::Value << c.agent.actor_output_init_scale
    << YAML::Key << "initial_gains" << YAML::Value << YAML::Flow << c.initial_gains
    << YAML::Key << "pretrain_table" << YAML::Value << c.pretrain_table
    << YAML::Key << "pretrain_steps" << YAML::Value << c.pretrain_steps
    << YAML::Key << "pretrain_learning_rate" << YAML::Value << c.pretrain_learning_rate << YAML::EndMap;
  e << YAML::Key << "agent" << YAML::Value << YAML::BeginMap
    << YAML::Key << "gamma" << YAML::Value << c.gamma
    << YAML::Key << "tau" << YAML::Value << c.agent.tau
    << YAML::Key << "actor_learning_rate" << YAML::Value << c.agent.actor_adam.learning_rate
    << YAML::Key << "critic_learning_rate" << YAML::Value << c.agent.critic_adam.learning_rate
    << YAML::Key << "learning_rate_schedule" << YAML::Value
    << std::string(LearningRateScheduleName(c.agent.learning_rate_schedule.kind))
    << YAML::Key << "learning_rate_final_fraction" << YAML::Value << c.agent.learning_rate_schedule.final_fraction
    << YAML::Key << "l2" << YAML::Value << c.agent.critic_adam.l2
    << YAML::Key << "grad_clip_norm" << YAML::Value << c.agent.critic_adam.grad_clip_norm
    << YAML::Key << "batch_size" << YAML::Value << c.batch_size
    << YAML::Key << "replay_capacity" << YAML::Value << c.replay_capacity
    << YAML::Key << "prioritised_replay" << YAML::Value << c.prioritised_replay.enabled
    << YAML::Key << "priority_alpha" << YAML::Value << c.prioritised_replay.alpha
    << YAML::Key << "priority_beta0" << YAML::Value << c.prioritised_replay.beta0
    << YAML::Key << "priority_epsilon" << YAML::Value << c.prioritised_replay.epsilon
    << YAML::Key << "updates_per_step" << YAML::Value << c.updates_per_step
    << YAML::Key << "action_repeat" << YAML::Value << c.action_repeat
    << YAML::Key << "n_step" << YAML::Value << c.n_step
    << YAML::Key << "warmup_steps" << YAML::Value << c.warmup_steps
    << YAML::Key << "critic_warmup_updates" << YAML::Value << c.critic_warmup_updates
    << YAML::Key << "twin_critics" << YAML::Value << c.agent.twin_critics
    << YAML::Key << "target_noise" << YAML::Value << c.agent.target_noise
    << YAML::Key << "target_noise_clip" << YAML::Value << c.agent.target_noise_clip
    << YAML::Key << "actor_delay" << YAML::Value << c.agent.actor_delay << YAML::EndMap;
  e << YAML::Key << "noise" << YAML::Value << YAML::BeginMap
    << YAML::Key << "type" << YAML::Value << std::string(NoiseTypeName(c.noise_type))
    << YAML::Key << "mean" << YAML::Value << c.noise.mean
    << YAML::Key << "theta" << YAML::Value << c.noise.theta
    << YAML::Key << "sigma" << YAML::Value << YAML::Flow << c.noise.sigma
    << YAML::Key << "sigma_decay" << YAML::Value << c.noise.sigma_decay
    << YAML::Key << "sigma_min" << YAML::Value << c.noise.sigma_min
    << YAML::Key << "dt" << YAML::Value << c.noise.dt << YAML::EndMap;
  e << YAML::Key << "divergence" << YAML::Value << YAML::BeginMap
    << YAML::Key << "alpha_max_deg" << YAML::Value << c.divergence_alpha_deg
    << YAML::Key << "penalty_per_step" << YAML::Value << c.divergence_penalty_per_step
    << YAML::Key << "bootstrap_on_truncation" << YAML::Value << c.bootstrap_on_truncation
    << YAML::EndMap;
  e << YAML::Key << "checkpoint" << YAML::Value << YAML::BeginMap
    << YAML::Key << "every_episodes" << YAML::Value << c.checkpoint_every
    << YAML::Key << "snapshot_every_episodes" << YAML::Value << c.snapshot_every
    << YAML::Key << "save_replay" << YAML::Value << c.save_replay << YAML::EndMap;
  e << YAML::Key << "run" << YAML::Value << YAML::BeginMap
    << YAML::Key << "average_window" << YAML::Value << c.average_window
    << YAML::Key << "max_wall_s" << YAML::Value << c.max_wall_s
    << YAML::Key << "server_loss_timeout_s" << YAML::Value << c.server_loss_timeout_s
    << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace aeropilot::ddpg
