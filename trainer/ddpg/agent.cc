#include "trainer/ddpg/agent.h"

#include "trainer/ddpg/critic_loss.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

namespace aeropilot::ddpg {

namespace {
std::vector<int> Sizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> s{in};
  s.insert(s.end(), hidden.begin(), hidden.end());
  s.push_back(out);
  return s;
}
}  // namespace

Agent::Agent(const AgentOptions& o, uint64_t seed) : options_(o), rng_(seed) {
  actor_ = nn::Mlp(Sizes(o.obs_size, o.actor_hidden, o.action_size), nn::OutputActivation::kTanh);
  actor_.Initialise(rng_, o.actor_output_init_scale);
  if (!o.initial_u.empty()) {
    for (int i = 0; i < o.action_size; ++i) {
      const double u = std::clamp(o.initial_u[i], -0.999, 0.999);
      actor_.params().biases.back()(i) = static_cast<float>(std::atanh(u));
    }
  }
  target_actor_ = actor_;
  const int n_critics = o.twin_critics ? 2 : 1;
  for (int k = 0; k < n_critics; ++k) {
    nn::Mlp c(Sizes(o.critic_obs_size + o.action_size, o.critic_hidden, 1),
              nn::OutputActivation::kLinear);
    c.Initialise(rng_);
    critics_.push_back(c);
    target_critics_.push_back(c);
    critic_opts_.emplace_back(c.params(), o.critic_adam);
    critic_grads_.push_back(nn::Parameters::ZerosLike(c.params()));
  }
  actor_opt_ = nn::Adam(actor_.params(), o.actor_adam);
  actor_grad_ = nn::Parameters::ZerosLike(actor_.params());
}

const nn::MatrixF& Agent::Act(const nn::MatrixF& obs) { return actor_.Forward(obs, &act_ws_); }

double Agent::FitActor(const nn::MatrixF& obs, const nn::MatrixF& u, int steps, double learning_rate) {
  nn::AdamOptions options;
  options.learning_rate = learning_rate;
  nn::Adam opt(actor_.params(), options);
  nn::Parameters grad = nn::Parameters::ZerosLike(actor_.params());
  nn::Mlp::Workspace ws;
  const float inv_n = 1.0f / static_cast<float>(obs.cols());
  for (int i = 0; i < steps; ++i) {
    const nn::MatrixF& y = actor_.Forward(obs, &ws);
    nn::MatrixF dy = (y - u) * inv_n;  // d/dy of mean 0.5 |y - u|^2
    grad.SetZero();
    actor_.Backward(&ws, dy, &grad, nullptr);
    opt.Step(&actor_.params(), &grad);
  }
  target_actor_ = actor_;
  const nn::MatrixF& y = actor_.Forward(obs, &ws);
  return std::sqrt(static_cast<double>((y - u).squaredNorm()) / static_cast<double>(u.size()));
}

void Agent::CriticStep(int k, const nn::MatrixF& input, const nn::MatrixF& y, const nn::MatrixF& weight,
                       UpdateStats* stats) {
  const nn::MatrixF& q = critics_[k].Forward(input, &critic_ws_);
  const double loss = CriticLoss(q, y, weight, &dq_);
  if (k == 0) {
    stats->critic_loss = loss;
    stats->mean_q = static_cast<double>(q.mean());
    if (weight.size() != 0) td_error_ = q - y;  // prioritised replay's new priorities
  }
  critic_grads_[k].SetZero();
  critics_[k].Backward(&critic_ws_, dq_, &critic_grads_[k], nullptr);
  critic_opts_[k].Step(&critics_[k].params(), &critic_grads_[k]);
}

UpdateStats Agent::Update(const Batch& b, bool train_actor) {
  UpdateStats stats;
  const int n = static_cast<int>(b.reward.cols());
  const int co = options_.critic_obs_size, a = options_.action_size;

  // Target: y = r + discount (1 - done) min_k Q'_k(s', clip(mu'(s') + eps)).
  next_u_ = target_actor_.Forward(b.next_obs, &target_actor_ws_);
  if (options_.target_noise > 0.0) {
    const float clip = static_cast<float>(options_.target_noise_clip);
    const float sd = static_cast<float>(options_.target_noise);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < a; ++i)
        next_u_(i, j) = std::clamp(next_u_(i, j) + std::clamp(sd * normal_(rng_), -clip, clip),
                                   -1.0f, 1.0f);
  }
  target_input_.resize(co + a, n);
  target_input_.topRows(co) = b.next_critic_obs;
  target_input_.bottomRows(a) = next_u_;
  for (size_t k = 0; k < target_critics_.size(); ++k) {
    const nn::MatrixF& q = target_critics_[k].Forward(target_input_, &target_critic_ws_);
    if (k == 0) q_min_ = q;
    else q_min_ = q_min_.cwiseMin(q);
  }
  y_ = b.reward.array() + b.discount.array() * (1.0f - b.done.array()) * q_min_.array();

  // The rates of this update; a constant schedule leaves them as configured.
  if (options_.learning_rate_schedule.kind != LearningRateScheduleKind::kConstant) {
    const double f = options_.learning_rate_schedule.Fraction(updates_);
    actor_opt_.set_learning_rate(options_.actor_adam.learning_rate * f);
    for (nn::Adam& opt : critic_opts_) opt.set_learning_rate(options_.critic_adam.learning_rate * f);
  }

  critic_input_.resize(co + a, n);
  critic_input_.topRows(co) = b.critic_obs;
  critic_input_.bottomRows(a) = b.action;
  for (size_t k = 0; k < critics_.size(); ++k)
    CriticStep(static_cast<int>(k), critic_input_, y_, b.weight, &stats);

  ++updates_;
  const bool delayed_step = (updates_ % options_.actor_delay) == 0;
  const float tau = static_cast<float>(options_.tau);
  if (delayed_step) {
    if (train_actor) {
      // Actor: ascend Q_1(s, mu(s)); dL/du from the critic's input gradient.
      const nn::MatrixF& u = actor_.Forward(b.obs, &actor_ws_);
      critic_input_.bottomRows(a) = u;
      critics_[0].Forward(critic_input_, &critic_ws_);
      dq_.setConstant(1, n, -1.0f / static_cast<float>(n));
      critics_[0].Backward(&critic_ws_, dq_, nullptr, &dinput_);
      du_ = dinput_.bottomRows(a);
      actor_grad_.SetZero();
      actor_.Backward(&actor_ws_, du_, &actor_grad_, nullptr);
      actor_opt_.Step(&actor_.params(), &actor_grad_);
      target_actor_.SoftUpdateFrom(actor_, tau);
      stats.actor_updated = true;
    }
    for (size_t k = 0; k < critics_.size(); ++k) target_critics_[k].SoftUpdateFrom(critics_[k], tau);
  }
  return stats;
}

void Agent::AddTo(nn::TensorArchive* archive) const {
  archive->AddParameters("target_actor/", target_actor_.params());
  archive->AddParameters("adam_actor/m/", actor_opt_.first_moment());
  archive->AddParameters("adam_actor/v/", actor_opt_.second_moment());
  for (size_t k = 0; k < critics_.size(); ++k) {
    const std::string s = std::to_string(k);
    archive->AddParameters("critic" + s + "/", critics_[k].params());
    archive->AddParameters("target_critic" + s + "/", target_critics_[k].params());
    archive->AddParameters("adam_critic" + s + "/m/", critic_opts_[k].first_moment());
    archive->AddParameters("adam_critic" + s + "/v/", critic_opts_[k].second_moment());
  }
  // The actor itself is written by the Policy (same "actor/" tensors).
  archive->AddParameters("actor/", actor_.params());
  nlohmann::json& m = archive->metadata()["agent"];
  m["updates"] = updates_;
  m["adam_actor_steps"] = actor_opt_.step_count();
  m["adam_critic_steps"] = nlohmann::json::array();
  for (const auto& opt : critic_opts_) m["adam_critic_steps"].push_back(opt.step_count());
  m["rng"] = RngState();
}

absl::Status Agent::ReadFrom(const nn::TensorArchive& archive) {
  auto read = [&](const std::string& prefix, nn::Parameters* p) {
    return archive.ReadParameters(prefix, p);
  };
  for (auto [prefix, params] : {std::pair{"actor/", &actor_.params()},
                                {"target_actor/", &target_actor_.params()},
                                {"adam_actor/m/", &actor_opt_.first_moment()},
                                {"adam_actor/v/", &actor_opt_.second_moment()}})
    if (absl::Status s = read(prefix, params); !s.ok()) return s;
  for (size_t k = 0; k < critics_.size(); ++k) {
    const std::string s = std::to_string(k);
    for (auto [prefix, params] : {std::pair{"critic" + s + "/", &critics_[k].params()},
                                  {"target_critic" + s + "/", &target_critics_[k].params()},
                                  {"adam_critic" + s + "/m/", &critic_opts_[k].first_moment()},
                                  {"adam_critic" + s + "/v/", &critic_opts_[k].second_moment()}})
      if (absl::Status st = read(prefix, params); !st.ok()) return st;
  }
  const nlohmann::json& meta = archive.metadata();
  const nlohmann::json m = meta.contains("agent") ? meta["agent"] : nlohmann::json();
  const nlohmann::json steps = m.is_object() ? m.value("adam_critic_steps", nlohmann::json()) : nlohmann::json();
  if (!m.is_object() || !m.value("updates", nlohmann::json()).is_number_integer() ||
      !m.value("adam_actor_steps", nlohmann::json()).is_number_integer() || !steps.is_array() ||
      steps.size() != critic_opts_.size() || !m.value("rng", nlohmann::json()).is_string())
    return absl::InvalidArgumentError(
        "checkpoint: metadata.agent: missing or incomplete (updates, adam_actor_steps, "
        "adam_critic_steps, rng)");
  updates_ = m["updates"].get<int64_t>();
  actor_opt_.set_step_count(m["adam_actor_steps"].get<int64_t>());
  for (size_t k = 0; k < critic_opts_.size(); ++k) {
    if (!steps[k].is_number_integer())
      return absl::InvalidArgumentError("checkpoint: metadata.agent.adam_critic_steps: not integers");
    critic_opts_[k].set_step_count(steps[k].get<int64_t>());
  }
  return SetRngState(m["rng"].get<std::string>());
}

std::string Agent::RngState() const {
  std::ostringstream s;
  s << rng_;
  return s.str();
}

absl::Status Agent::SetRngState(const std::string& text) {
  std::istringstream s(text);
  s >> rng_;
  normal_.reset();
  if (!s) return absl::InvalidArgumentError("checkpoint: metadata.agent.rng: not a generator state");
  return absl::OkStatus();
}

}  // namespace aeropilot::ddpg
