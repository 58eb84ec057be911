#include "nn/policy.h"

#include "nn/brief_text.h"

#include <climits>
#include <cstdio>
#include <cstdlib>

namespace aeropilot::nn {

namespace {

absl::Status Bad(const std::string& what) {
  return absl::InvalidArgumentError("checkpoint: " + what);
}

// The checkpoint's content version: absent is 1 (files written before the
// field existed).
absl::StatusOr<int> FormatVersion(const nlohmann::json& meta) {
  if (!meta.contains("format_version")) return 1;
  const nlohmann::json& v = meta["format_version"];
  if (!v.is_number_integer()) return Bad("metadata.format_version: " + BriefJson(v) + " is not an integer");
  const int version = v.get<int>();
  if (version < 1 || version > kCheckpointFormatVersion)
    return Bad("metadata.format_version: " + std::to_string(version) +
               " is not supported (this reader knows 1.." +
               std::to_string(kCheckpointFormatVersion) + ")");
  return version;
}

}  // namespace

std::string_view ActionModeName(ActionMode mode) {
  return mode == ActionMode::kFin ? "fin" : "gains";
}

std::optional<ActionMode> ParseActionMode(std::string_view name) {
  if (name == "gains") return ActionMode::kGains;
  if (name == "fin") return ActionMode::kFin;
  return std::nullopt;
}

Policy::Policy(ObservationNormaliser normaliser, Mlp actor, ActionMap action_map,
               ActionMode action_mode, int decision_interval, nlohmann::json info)
    : normaliser_(std::move(normaliser)),
      actor_(std::move(actor)),
      action_map_(std::move(action_map)),
      action_mode_(action_mode),
      decision_interval_(decision_interval),
      info_(std::move(info)) {}

absl::StatusOr<Policy> Policy::Create(ObservationNormaliser normaliser, Mlp actor,
                                      ActionMap action_map, ActionMode action_mode,
                                      int decision_interval, nlohmann::json info) {
  if (actor.sizes().empty()) return absl::InvalidArgumentError("policy.actor: empty network");
  if (normaliser.size() != actor.input_size())
    return absl::InvalidArgumentError(
        "policy.normalisation: " + std::to_string(normaliser.size()) +
        " entries for an actor with " + std::to_string(actor.input_size()) + " inputs");
  if (action_map.size() != actor.output_size())
    return absl::InvalidArgumentError(
        "policy.action_map: " + std::to_string(action_map.size()) +
        " dimensions for an actor with " + std::to_string(actor.output_size()) + " outputs");
  if (actor.output_activation() != OutputActivation::kTanh)
    return absl::InvalidArgumentError("policy.actor: the output activation must be tanh");
  if (decision_interval < 1)
    return absl::InvalidArgumentError("policy.decision_interval: " +
                                      std::to_string(decision_interval) + " is not >= 1");
  return Policy(std::move(normaliser), std::move(actor), std::move(action_map), action_mode,
                decision_interval, std::move(info));
}

absl::StatusOr<Policy> Policy::FromArchive(const TensorArchive& archive,
                                           const CheckpointLimits& limits) {
  const nlohmann::json& meta = archive.metadata();
  const absl::StatusOr<int> version = FormatVersion(meta);
  if (!version.ok()) return version.status();
  if (!meta.contains("policy") || !meta["policy"].is_object()) return Bad("no 'policy' metadata");
  const nlohmann::json& p = meta["policy"];

  if (!p.contains("layers") || !p["layers"].is_array() || p["layers"].size() < 2)
    return Bad("policy.layers: missing or fewer than two sizes");
  // Each layer needs two tensors: more layers than tensors allowed cannot be
  // present (and would not be worth a loop over the header).
  if (p["layers"].size() - 1 > limits.max_tensors / 2)
    return absl::ResourceExhaustedError(
        "checkpoint: policy.layers: " + std::to_string(p["layers"].size()) +
        " sizes need more tensors than the limit of " + std::to_string(limits.max_tensors) +
        " (max_tensors)");
  std::vector<int> sizes;
  for (const auto& n : p["layers"]) {
    if (!n.is_number_integer() || (n.is_number_unsigned() && n.get<uint64_t>() > INT64_MAX) ||
        n.get<int64_t>() <= 0)
      return Bad("policy.layers: " + BriefJson(n) + " is not a layer size");
    if (n.get<int64_t>() > limits.max_layer_width)
      return absl::ResourceExhaustedError(
          "checkpoint: policy.layers: a layer of " + std::to_string(n.get<int64_t>()) +
          " units exceeds the limit of " + std::to_string(limits.max_layer_width) +
          " (max_layer_width)");
    sizes.push_back(static_cast<int>(n.get<int64_t>()));
  }
  // Widths are at most max_layer_width (int) and the layers at most
  // max_tensors / 2, so the sum stays far inside int64.
  int64_t parameters = 0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l)
    parameters += int64_t{sizes[l]} * sizes[l + 1] + sizes[l + 1];
  if (parameters > limits.max_parameters)
    return absl::ResourceExhaustedError(
        "checkpoint: policy.layers: " + std::to_string(parameters) +
        " parameters exceed the limit of " + std::to_string(limits.max_parameters) +
        " (max_parameters)");
  // Every tensor the layers declare must be there, of its shape, before the
  // network is allocated: its zeros may cost no more than the bytes sent.
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    const std::string layer = std::to_string(l);
    if (absl::Status s = archive.Expect("actor/w" + layer, "f32", {sizes[l + 1], sizes[l]}); !s.ok())
      return s;
    if (absl::Status s = archive.Expect("actor/b" + layer, "f32", {sizes[l + 1]}); !s.ok()) return s;
  }
  if (p.value("hidden_activation", nlohmann::json("relu")) != "relu" ||
      p.value("output_activation", nlohmann::json("tanh")) != "tanh")
    return Bad("only relu hidden / tanh output actors are supported");
  if (!p.contains("action_mode") || !p["action_mode"].is_string())
    return Bad("policy.action_mode: missing or not a string");
  const std::optional<ActionMode> mode = ParseActionMode(p["action_mode"].get<std::string>());
  if (!mode) return Bad("policy.action_mode: " + BriefJson(p["action_mode"]) + " is not gains|fin");

  int interval = 1;
  if (*version >= 2) {
    if (!p.contains("decision_interval") || !p["decision_interval"].is_number_integer())
      return Bad("policy.decision_interval: missing or not an integer (format_version 2)");
    const int64_t n = p["decision_interval"].get<int64_t>();
    if (n < 1 || n > 1000000)
      return Bad("policy.decision_interval: " + std::to_string(n) + " is not >= 1");
    interval = static_cast<int>(n);
  }

  if (!p.contains("normalisation")) return Bad("policy.normalisation: missing");
  absl::StatusOr<ObservationNormaliser> normaliser = ObservationNormaliser::FromJson(p["normalisation"]);
  if (!normaliser.ok()) return Bad("policy." + std::string(normaliser.status().message()));
  if (!p.contains("action_map")) return Bad("policy.action_map: missing");
  absl::StatusOr<ActionMap> map = ActionMap::FromJson(p["action_map"]);
  if (!map.ok()) return Bad("policy." + std::string(map.status().message()));

  Mlp actor(sizes, OutputActivation::kTanh);
  if (absl::Status s = archive.ReadParameters("actor/", &actor.params()); !s.ok()) return s;
  nlohmann::json info = p.value("info", nlohmann::json::object());
  absl::StatusOr<Policy> policy = Create(*std::move(normaliser), std::move(actor), *std::move(map),
                                         *mode, interval, std::move(info));
  if (!policy.ok()) return Bad(std::string(policy.status().message()));
  return policy;
}

absl::StatusOr<Policy> Policy::FromBytes(std::string_view bytes, const CheckpointLimits& limits) {
  absl::StatusOr<TensorArchive> archive = TensorArchive::Parse(bytes, limits);
  if (!archive.ok()) return archive.status();
  return FromArchive(*archive, limits);
}

absl::StatusOr<Policy> Policy::Load(const std::string& path, const CheckpointLimits& limits) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path, limits.max_bytes);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<Policy> policy = FromBytes(*bytes, limits);
  if (!policy.ok())
    return absl::Status(policy.status().code(), path + ": " + std::string(policy.status().message()));
  return policy;
}

void Policy::AddTo(TensorArchive* archive) const {
  archive->AddParameters("actor/", actor_.params());
  archive->metadata()["format_version"] = kCheckpointFormatVersion;
  archive->metadata()["policy"] = {{"layers", actor_.sizes()},
                                   {"hidden_activation", "relu"},
                                   {"output_activation", "tanh"},
                                   {"normalisation", normaliser_.ToJson()},
                                   {"action_map", action_map_.ToJson()},
                                   {"action_mode", ActionModeName(action_mode_)},
                                   {"decision_interval", decision_interval_},
                                   {"info", info_}};
}

std::string Policy::ToBytes() const {
  TensorArchive archive;
  archive.metadata()["kind"] = kPolicyKind;
  AddTo(&archive);
  return archive.Serialize();
}

absl::Status Policy::Save(const std::string& path) const {
  return WriteFileAtomically(path, ToBytes());
}

Eigen::MatrixXf Policy::Squashed(const Eigen::MatrixXd& observations) const {
  if (observations.rows() != observation_size()) {
    std::fprintf(stderr, "nn::Policy: observation of %d values for an actor with %d inputs\n",
                 static_cast<int>(observations.rows()), observation_size());
    std::abort();
  }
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
