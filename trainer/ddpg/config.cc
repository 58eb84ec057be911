#include "trainer/ddpg/config.h"

#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

namespace aeropilot::ddpg {

namespace {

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
  void ReadChoice(const std::string& key, std::string* out, std::initializer_list<const char*> ok) {
    Read(key, out);
    std::string list;
    for (const char* c : ok) {
      if (*out == c) return;
      list += (list.empty() ? "" : "|") + std::string(c);
    }
    throw ConfigError(Where(key) + ": '" + *out + "' is not one of " + list);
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

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

TrainerConfig ParseConfig(const YAML::Node& root) {
  TrainerConfig c;
  {
    Section top(root, "");
    top.Read("name", &c.name);
    top.Read("seed", &c.seed);
    top.Read("episodes", &c.episodes, 1, 10000000);
    {
      Section env(top.Child("env"), "env");
      env.ReadChoice("reward", &c.env.reward, {"shaped", "unshaped"});
      env.ReadChoice("action_mode", &c.env.action_mode, {"gains", "fin"});
      env.ReadChoice("initial", &c.env.initial, {"random", "fixed"});
      env.Read("alpha0_deg", &c.env.alpha0_deg, -90.0, 90.0);
      env.Read("mach0", &c.env.mach0, 0.1, 10.0);
      env.Read("h0_m", &c.env.h0_m, 0.0, 30000.0);
      env.Read("command_mps2", &c.env.command_mps2, -1000.0, 1000.0);
      env.Read("substeps", &c.env.substeps, 1, 1000);
      env.Read("max_steps", &c.env.max_steps, 1, 100000);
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
      obs.ReadChoice("critic", &c.critic_observation, {"policy", "full_state"});
    }
    {
      YAML::Node map = top.Child("action_map");
      if (map && map.IsScalar()) {
        c.action_map_name = map.as<std::string>();
        if (c.action_map_name != "paper" && c.action_map_name != "sign_aware")
          throw ConfigError("action_map: '" + c.action_map_name +
                            "' is not paper|sign_aware or a list of dimensions");
      } else if (map && map.IsSequence()) {
        c.action_map_name = "custom";
        for (size_t i = 0; i < map.size(); ++i) {
          Section d(map[i], "action_map[" + std::to_string(i) + "]");
          nn::ActionDimension dim;
          std::string scale = "linear";
          d.Read("name", &dim.name);
          d.Read("low", &dim.low);
          d.Read("high", &dim.high);
          d.ReadChoice("scale", &scale, {"linear", "log"});
          dim.scale = scale == "log" ? nn::ActionScale::kLog : nn::ActionScale::kLinear;
          c.action_map_custom.push_back(dim);
        }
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
      for (int s : c.agent.actor_hidden)
        if (s <= 0) throw ConfigError("network.actor_hidden: sizes must be > 0");
      for (int s : c.agent.critic_hidden)
        if (s <= 0) throw ConfigError("network.critic_hidden: sizes must be > 0");
    }
    {
      Section ag(top.Child("agent"), "agent");
      ag.Read("gamma", &c.agent.gamma, 0.0, 1.0);
      ag.Read("tau", &c.agent.tau, 1e-9, 1.0);
      ag.Read("actor_learning_rate", &c.agent.actor_adam.learning_rate, 0.0, 1.0);
      ag.Read("critic_learning_rate", &c.agent.critic_adam.learning_rate, 0.0, 1.0);
      double l2 = 6e-3, clip = 1.0;
      ag.Read("l2", &l2, 0.0, 1.0);
      ag.Read("grad_clip_norm", &clip, 0.0, kInf);
      c.agent.actor_adam.l2 = c.agent.critic_adam.l2 = l2;
      c.agent.actor_adam.grad_clip_norm = c.agent.critic_adam.grad_clip_norm = clip;
      ag.Read("batch_size", &c.batch_size, 1, 65536);
      ag.Read("replay_capacity", &c.replay_capacity, int64_t{1}, int64_t{100000000});
      ag.Read("updates_per_step", &c.updates_per_step, 0.0, 64.0);
      ag.Read("action_repeat", &c.action_repeat, 1, 1000);
      ag.Read("warmup_steps", &c.warmup_steps, int64_t{0}, int64_t{1} << 40);
      ag.Read("critic_warmup_updates", &c.critic_warmup_updates, int64_t{0}, int64_t{1} << 40);
      ag.Read("twin_critics", &c.agent.twin_critics);
      ag.Read("target_noise", &c.agent.target_noise, 0.0, 2.0);
      ag.Read("target_noise_clip", &c.agent.target_noise_clip, 0.0, 2.0);
      ag.Read("actor_delay", &c.agent.actor_delay, 1, 1000);
    }
    {
      Section n(top.Child("noise"), "noise");
      n.ReadChoice("type", &c.noise_type, {"ou", "gaussian"});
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
      Section d(top.Child("divergence"), "divergence");
      d.Read("alpha_max_deg", &c.divergence_alpha_deg, 1.0, 180.0);
      d.Read("penalty_per_step", &c.divergence_penalty_per_step, 0.0, 1e6);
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
  // Cross-field checks, with the derived parts built once so errors surface now.
  try {
    nn::ActionMap map = c.ActionMap();
    if (map.size() != c.ActionSize())
      throw ConfigError("action_map: " + std::to_string(map.size()) + " dimensions for " +
                        std::to_string(c.ActionSize()) + " actions");
    c.Normaliser();
    if (!c.initial_gains.empty() && static_cast<int>(c.initial_gains.size()) != c.ActionSize())
      throw ConfigError("network.initial_gains: need " + std::to_string(c.ActionSize()) + " values");
    if (c.noise.sigma.size() != 1 && static_cast<int>(c.noise.sigma.size()) != c.ActionSize())
      throw ConfigError("noise.sigma: need 1 or " + std::to_string(c.ActionSize()) + " values");
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
  if (c.env.max_steps % c.action_repeat != 0)
    throw ConfigError("agent.action_repeat: " + std::to_string(c.action_repeat) +
                      " does not divide env.max_steps " + std::to_string(c.env.max_steps) +
                      " (a truncated decision would bootstrap with the wrong discount)");
  c.agent.obs_size = c.ObservationSize();
  c.agent.action_size = c.ActionSize();
  c.agent.critic_obs_size = c.CriticObservationSize();
  return c;
}

nn::ActionMap TrainerConfig::ActionMap() const {
  if (action_map_name == "custom") {
    absl::StatusOr<nn::ActionMap> map = nn::ActionMap::Create(action_map_custom);
    if (!map.ok()) throw ConfigError(std::string(map.status().message()));
    return *std::move(map);
  }
  if (env.action_mode == "fin") {
    if (action_map_name == "sign_aware")
      throw ConfigError("action_map: sign_aware applies to the gains mode only");
    return nn::ActionMap::Fin();
  }
  return action_map_name == "sign_aware" ? nn::ActionMap::SignAwareGains() : nn::ActionMap::PaperGains();
}

nn::ObservationNormaliser TrainerConfig::Normaliser() const {
  const int n = ObservationSize();
  if (!normalise) return nn::ObservationNormaliser::Identity(n);
  std::vector<double> offset = obs_offset, scale = obs_scale;
  if (offset.empty()) offset.assign(n, 0.0);
  if (scale.empty()) {
    // Gains: the paper's table. Fin: (alpha, q, M, h, a_z, a_ref) with the
    // same alpha, M, h constants, 1 rad/s for q and the 100 m/s^2 command.
    if (n == 3) scale = {20.0 * kDeg, 4.0, 14000.0};
    else scale = {20.0 * kDeg, 1.0, 4.0, 14000.0, 100.0, 100.0};
  }
  if (static_cast<int>(offset.size()) != n || static_cast<int>(scale.size()) != n)
    throw ConfigError("observation: offset and scale need " + std::to_string(n) + " values");
  absl::StatusOr<nn::ObservationNormaliser> normaliser = nn::ObservationNormaliser::Create(offset, scale);
  if (!normaliser.ok()) throw ConfigError("observation: " + std::string(normaliser.status().message()));
  return *std::move(normaliser);
}

int TrainerConfig::CriticObservationSize() const {
  // full_state: (alpha, q, theta, M, h, delta, delta_dot, a_z, a_ref, x_I, t).
  return critic_observation == "full_state" ? 11 : ObservationSize();
}

YAML::Node LoadConfigFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError("config file '" + path + "': " + e.what());
  }
}

void SetConfigValue(YAML::Node& root, const std::string& path, const std::string& value) {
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

std::string ConfigToYaml(const TrainerConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "seed" << YAML::Value << c.seed;
  e << YAML::Key << "episodes" << YAML::Value << c.episodes;
  e << YAML::Key << "env" << YAML::Value << YAML::BeginMap
    << YAML::Key << "reward" << YAML::Value << c.env.reward
    << YAML::Key << "action_mode" << YAML::Value << c.env.action_mode
    << YAML::Key << "initial" << YAML::Value << c.env.initial
    << YAML::Key << "alpha0_deg" << YAML::Value << c.env.alpha0_deg
    << YAML::Key << "mach0" << YAML::Value << c.env.mach0
    << YAML::Key << "h0_m" << YAML::Value << c.env.h0_m
    << YAML::Key << "command_mps2" << YAML::Value << c.env.command_mps2
    << YAML::Key << "substeps" << YAML::Value << c.env.substeps
    << YAML::Key << "max_steps" << YAML::Value << c.env.max_steps << YAML::EndMap;
  e << YAML::Key << "parallel" << YAML::Value << YAML::BeginMap
    << YAML::Key << "episodes_per_worker" << YAML::Value << c.episodes_per_worker
    << YAML::Key << "workers_per_target" << YAML::Value << c.workers_per_target << YAML::EndMap;
  const nn::ObservationNormaliser norm = c.Normaliser();
  e << YAML::Key << "observation" << YAML::Value << YAML::BeginMap
    << YAML::Key << "normalise" << YAML::Value << c.normalise
    << YAML::Key << "offset" << YAML::Value << YAML::Flow << norm.offset()
    << YAML::Key << "scale" << YAML::Value << YAML::Flow << norm.scale()
    << YAML::Key << "critic" << YAML::Value << c.critic_observation << YAML::EndMap;
  e << YAML::Key << "action_map" << YAML::Value << YAML::BeginSeq;
  const nn::ActionMap map = c.ActionMap();
  for (const auto& d : map.dims())
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << d.name
      << YAML::Key << "low" << YAML::Value << d.low << YAML::Key << "high" << YAML::Value << d.high
      << YAML::Key << "scale" << YAML::Value
      << (d.scale == nn::ActionScale::kLog ? "log" : "linear") << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::Key << "network" << YAML::Value << YAML::BeginMap
    << YAML::Key << "actor_hidden" << YAML::Value << YAML::Flow << c.agent.actor_hidden
    << YAML::Key << "critic_hidden" << YAML::Value << YAML::Flow << c.agent.critic_hidden
    << YAML::Key << "actor_output_init_scale" << YAML::Value << c.agent.actor_output_init_scale
    << YAML::Key << "initial_gains" << YAML::Value << YAML::Flow << c.initial_gains << YAML::EndMap;
  e << YAML::Key << "agent" << YAML::Value << YAML::BeginMap
    << YAML::Key << "gamma" << YAML::Value << c.agent.gamma
    << YAML::Key << "tau" << YAML::Value << c.agent.tau
    << YAML::Key << "actor_learning_rate" << YAML::Value << c.agent.actor_adam.learning_rate
    << YAML::Key << "critic_learning_rate" << YAML::Value << c.agent.critic_adam.learning_rate
    << YAML::Key << "l2" << YAML::Value << c.agent.critic_adam.l2
    << YAML::Key << "grad_clip_norm" << YAML::Value << c.agent.critic_adam.grad_clip_norm
    << YAML::Key << "batch_size" << YAML::Value << c.batch_size
    << YAML::Key << "replay_capacity" << YAML::Value << c.replay_capacity
    << YAML::Key << "updates_per_step" << YAML::Value << c.updates_per_step
    << YAML::Key << "action_repeat" << YAML::Value << c.action_repeat
    << YAML::Key << "warmup_steps" << YAML::Value << c.warmup_steps
    << YAML::Key << "critic_warmup_updates" << YAML::Value << c.critic_warmup_updates
    << YAML::Key << "twin_critics" << YAML::Value << c.agent.twin_critics
    << YAML::Key << "target_noise" << YAML::Value << c.agent.target_noise
    << YAML::Key << "target_noise_clip" << YAML::Value << c.agent.target_noise_clip
    << YAML::Key << "actor_delay" << YAML::Value << c.agent.actor_delay << YAML::EndMap;
  e << YAML::Key << "noise" << YAML::Value << YAML::BeginMap
    << YAML::Key << "type" << YAML::Value << c.noise_type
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
