#include "trainer/config_flags.h"

namespace aeropilot::trainer {

namespace {
struct FlagDef {
  const char* flag;
  const char* path;
  const char* help;
};
// The paper's tables (hyper-parameters, normalisation) and the variant switches.
constexpr FlagDef kFlags[] = {
    {"--episodes", "episodes", "Maximum permissible episodes (paper: 1000)"},
    {"--seed", "seed", "Seed of everything (networks, noise, replay, episode starts)"},
    {"--name", "name", "Run name written to the outputs"},
    {"--max-steps", "env.max_steps", "Maximum permissible steps per episode (paper: 200)"},
    {"--reward", "env.reward", "shaped | unshaped"},
    {"--action-mode", "env.action_mode", "gains | fin"},
    {"--initial", "env.initial", "random (envelope) | fixed (alpha0/mach0/h0)"},
    {"--alpha0-deg", "env.alpha0_deg", "Fixed set point: initial alpha [deg]"},
    {"--mach0", "env.mach0", "Fixed set point: initial Mach"},
    {"--h0-m", "env.h0_m", "Fixed set point: initial height [m]"},
    {"--substeps", "env.substeps", "RK4 substeps per control step"},
    {"--normalise", "observation.normalise", "Observation normalisation true|false"},
    {"--critic-observation", "observation.critic", "policy | full_state"},
    {"--action-map", "action_map", "paper | sign_aware"},
    {"--actor-lr", "agent.actor_learning_rate", "Actor learning rate (paper: 1e-3)"},
    {"--critic-lr", "agent.critic_learning_rate", "Critic learning rate (paper: 1e-3)"},
    {"--l2", "agent.l2", "L2 regularisation constant (paper: 6e-3)"},
    {"--grad-clip", "agent.grad_clip_norm", "Gradient upper bound per tensor (paper: 1)"},
    {"--gamma", "agent.gamma", "Discount factor (paper: 0.99)"},
    {"--tau", "agent.tau", "Target smoothing constant (paper: 1e-3)"},
    {"--batch-size", "agent.batch_size", "Mini-batch size (paper: 64)"},
    {"--replay-capacity", "agent.replay_capacity", "Experience buffer size (paper: 5e5)"},
    {"--updates-per-step", "agent.updates_per_step", "Gradient updates per env step (paper: 1)"},
    {"--action-repeat", "agent.action_repeat", "Control steps each decision is held (paper: 1)"},
    {"--twin-critics", "agent.twin_critics", "TD3 twin critics true|false"},
    {"--target-noise", "agent.target_noise", "TD3 target smoothing noise std (0: off)"},
    {"--actor-delay", "agent.actor_delay", "TD3 delayed actor updates (1: every update)"},
    {"--critic-warmup-updates", "agent.critic_warmup_updates", "Critic-only updates first"},
    {"--sigma", "noise.sigma", "Initial noise sigma, one value or [a, b, c, d] (paper: 0.1)"},
    {"--sigma-decay", "noise.sigma_decay", "Noise decay rate per step (paper: 1e-6)"},
    {"--theta", "noise.theta", "Mean attraction constant (paper: 0.15)"},
    {"--noise-mean", "noise.mean", "Mean of exploration noise (paper: 0)"},
    {"--episodes-per-worker", "parallel.episodes_per_worker", "Episodes per Session message"},
    {"--workers-per-target", "parallel.workers_per_target", "Session streams per --target"},
    {"--checkpoint-every", "checkpoint.every_episodes", "Save the whole state every K episodes"},
    {"--save-replay", "checkpoint.save_replay", "Include the replay buffer in the state true|false"},
    {"--max-wall-s", "run.max_wall_s", "Stop after this many seconds with a checkpoint (0: no limit)"},
    {"--server-loss-timeout-s", "run.server_loss_timeout_s", "Stop if no server answers this long"},
};
}  // namespace

void AddConfigFlags(CLI::App& app, ConfigOverrides* overrides) {
  for (const FlagDef& f : kFlags) {
    const std::string path = f.path;
    app.add_option_function<std::string>(
        f.flag, [overrides, path](const std::string& v) { overrides->emplace_back(path, v); },
        std::string(f.help) + " [" + path + "]");
  }
  app.add_option_function<std::vector<std::string>>(
         "--set",
         [overrides](const std::vector<std::string>& items) {
           for (const auto& item : items) {
             const auto eq = item.find('=');
             if (eq == std::string::npos || eq == 0)
               throw CLI::ValidationError("--set", "expected PATH=VALUE, got '" + item + "'");
             overrides->emplace_back(item.substr(0, eq), item.substr(eq + 1));
           }
         },
         "Override any config entry by YAML path, e.g. --set agent.tau=0.005 (repeatable)")
      ->allow_extra_args(false);
}

}  // namespace aeropilot::trainer
