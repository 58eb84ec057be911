#include "nn/policy.h"

#include <stdexcept>

namespace aeropilot::nn {

Policy::Policy(ObservationNormaliser normaliser, Mlp actor, ActionMap action_map,
               std::string action_mode, nlohmann::json info)
    : normaliser_(std::move(normaliser)),
      actor_(std::move(actor)),
      action_map_(std::move(action_map)),
      action_mode_(std::move(action_mode)),
      info_(std::move(info)) {
  if (action_mode_ != "gains" && action_mode_ != "fin")
    throw std::invalid_argument("policy.action_mode: '" + action_mode_ + "' is not gains|fin");
  if (actor_.sizes().empty()) throw std::invalid_argument("policy.actor: empty network");
  if (normaliser_.size() != actor_.input_size())
    throw std::invalid_argument("policy.normalisation: " + std::to_string(normaliser_.size()) +
                                " entries for an actor with " +
                                std::to_string(actor_.input_size()) + " inputs");
  if (action_map_.size() != actor_.output_size())
    throw std::invalid_argument("policy.action_map: " + std::to_string(action_map_.size()) +
                                " dimensions for an actor with " +
                                std::to_string(actor_.output_size()) + " outputs");
  if (actor_.output_activation() != OutputActivation::kTanh)
    throw std::invalid_argument("policy.actor: the output activation must be tanh");
}

Policy Policy::FromArchive(const TensorArchive& archive) {
  const nlohmann::json& meta = archive.metadata();
  if (!meta.contains("policy")) throw std::runtime_error("checkpoint: no 'policy' metadata");
  const nlohmann::json& p = meta.at("policy");
  try {
    const auto sizes = p.at("layers").get<std::vector<int>>();
    if (p.value("hidden_activation", "relu") != "relu" ||
        p.value("output_activation", "tanh") != "tanh")
      throw std::runtime_error("checkpoint: only relu hidden / tanh output actors are supported");
    Mlp actor(sizes, OutputActivation::kTanh);
    archive.ReadParameters("actor/", &actor.params());
    return Policy(ObservationNormaliser::FromJson(p.at("normalisation")), std::move(actor),
                  ActionMap::FromJson(p.at("action_map")), p.at("action_mode").get<std::string>(),
                  p.value("info", nlohmann::json::object()));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("checkpoint: bad policy metadata: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("checkpoint: ") + e.what());
  }
}

Policy Policy::FromBytes(std::string_view bytes) { return FromArchive(TensorArchive::Parse(bytes)); }

Policy Policy::Load(const std::string& path) { return FromBytes(ReadFileBytes(path)); }

void Policy::AddTo(TensorArchive* archive) const {
  archive->AddParameters("actor/", actor_.params());
  archive->metadata()["policy"] = {{"layers", actor_.sizes()},
                                   {"hidden_activation", "relu"},
                                   {"output_activation", "tanh"},
                                   {"normalisation", normaliser_.ToJson()},
                                   {"action_map", action_map_.ToJson()},
                                   {"action_mode", action_mode_},
                                   {"info", info_}};
}

std::string Policy::ToBytes() const {
  TensorArchive archive;
  archive.metadata()["kind"] = kPolicyKind;
  AddTo(&archive);
  return archive.Serialize();
}

void Policy::Save(const std::string& path) const { WriteFileAtomically(path, ToBytes()); }

Eigen::MatrixXf Policy::Squashed(const Eigen::MatrixXd& observations) const {
  if (observations.rows() != observation_size())
    throw std::invalid_argument("observation: expected " + std::to_string(observation_size()) +
                                " values, got " + std::to_string(observations.rows()));
  MatrixF x(observations.rows(), observations.cols());
  for (int j = 0; j < observations.cols(); ++j)
    for (int i = 0; i < observations.rows(); ++i)
      x(i, j) = static_cast<float>(normaliser_.Apply(i, observations(i, j)));
  Mlp::Workspace ws;
  return actor_.Forward(x, &ws);
}

Eigen::MatrixXd Policy::ActBatch(const Eigen::MatrixXd& observations) const {
  const Eigen::MatrixXf u = Squashed(observations);
  Eigen::MatrixXd actions(u.rows(), u.cols());
  for (int j = 0; j < u.cols(); ++j)
    for (int i = 0; i < u.rows(); ++i) actions(i, j) = action_map_.Map(i, u(i, j));
  return actions;
}

std::vector<double> Policy::Act(std::span<const double> observation) const {
  Eigen::MatrixXd obs(static_cast<int>(observation.size()), 1);
  for (size_t i = 0; i < observation.size(); ++i) obs(static_cast<int>(i), 0) = observation[i];
  const Eigen::MatrixXd a = ActBatch(obs);
  return std::vector<double>(a.data(), a.data() + a.size());
}

}  // namespace aeropilot::nn
