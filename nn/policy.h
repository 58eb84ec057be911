// A trained actor as a self-contained policy: observation normalisation, the
// actor network (ReLU hidden layers, tanh output), the action map and the
// decision interval, loaded from a checkpoint file or its bytes (format:
// docs/checkpoint-format.md).
//
// Contract:
//  - Act(raw observation) -> action in physical units. In gains mode the
//    observation is (alpha [rad], M, h [m]) and the action is
//    (K_DC, K_A, K_I, K_g); in fin mode the observation is
//    (alpha, q, M, h, a_z, a_ref) and the action is (delta_c [rad]).
//    The checkpoint carries the normalisation and the map; callers pass
//    exactly what the env server returns in EpisodeResult.observation and
//    send the result back as StepRequest.Item.action.
//  - decision_interval(): the control steps (0.01 s each) every action is
//    held before the actor is asked again, as in training (>= 1). A
//    checkpoint of format version 1, written before the field existed,
//    loads as 1.
//  - Computation is in float32 (as training); results match the numpy
//    loader (client/python/aeropilot/policy.py) within 1e-5 relative.
//  - Create/Load/FromBytes/FromArchive fail with absl::InvalidArgumentError
//    (or the file's errno status) whose message names what is wrong, or with
//    absl::ResourceExhaustedError naming the limit of CheckpointLimits
//    (nn/checkpoint_limits.h) a checkpoint exceeds; the actor's sizes are
//    checked against the limits and against the tensors present before the
//    network is allocated. A Policy never exists half-built. Nothing here
//    throws.
//  - A const Policy is safe to use from several threads at once.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <absl/status/status.h>
#include <absl/status/statusor.h>
#include <nlohmann/json.hpp>

#include "nn/action_map.h"
#include "nn/checkpoint_limits.h"
#include "nn/mlp.h"
#include "nn/observation_normaliser.h"
#include "nn/tensor_archive.h"

namespace aeropilot::nn {

inline constexpr char kPolicyKind[] = "aeropilot.policy";
// metadata["format_version"] written by this code. 1 (or absent): before the
// decision interval was recorded; 2: metadata["policy"]["decision_interval"].
inline constexpr int kCheckpointFormatVersion = 2;

// What the actor outputs: the four gains of the fixed three-loop autopilot,
// or the fin command directly.
enum class ActionMode { kGains, kFin };
// "gains" | "fin", as in the checkpoint and the configs.
std::string_view ActionModeName(ActionMode mode);
std::optional<ActionMode> ParseActionMode(std::string_view name);

class Policy {
 public:
  // Fails if the sizes of the parts disagree, the actor's output is not
  // tanh or decision_interval < 1.
  static absl::StatusOr<Policy> Create(ObservationNormaliser normaliser, Mlp actor,
                                       ActionMap action_map, ActionMode action_mode,
                                       int decision_interval,
                                       nlohmann::json info = nlohmann::json::object());

  static absl::StatusOr<Policy> Load(const std::string& path,
                                     const CheckpointLimits& limits = {});
  static absl::StatusOr<Policy> FromBytes(std::string_view bytes,
                                          const CheckpointLimits& limits = {});
  // From an archive holding "actor/w<l>", "actor/b<l>", metadata["policy"]
  // and (version 2) metadata["format_version"]; the layer sizes within
  // limits.max_layer_width and limits.max_parameters.
  static absl::StatusOr<Policy> FromArchive(const TensorArchive& archive,
                                            const CheckpointLimits& limits = {});

  // A checkpoint of kind kPolicyKind.
  std::string ToBytes() const;
  absl::Status Save(const std::string& path) const;  // atomic (tmp + fsync + rename)
  // Adds the actor tensors, metadata["policy"] and metadata["format_version"]
  // to `archive`.
  void AddTo(TensorArchive* archive) const;

  // One raw observation -> physical action. Precondition:
  // observation.size() == observation_size() (a violation aborts: callers
  // pass what the env server or sim produced for this policy's mode).
  std::vector<double> Act(std::span<const double> observation) const;
  // Batch form: observations (observation_size x n) -> actions (action_size x n).
  Eigen::MatrixXd ActBatch(const Eigen::MatrixXd& observations) const;
  // The actor's tanh output u in [-1, 1] for raw observations (columns).
  Eigen::MatrixXf Squashed(const Eigen::MatrixXd& observations) const;

  int observation_size() const { return actor_.input_size(); }
  int action_size() const { return actor_.output_size(); }
  ActionMode action_mode() const { return action_mode_; }
  int decision_interval() const { return decision_interval_; }
  const ObservationNormaliser& normaliser() const { return normaliser_; }
  const ActionMap& action_map() const { return action_map_; }
  const Mlp& actor() const { return actor_; }
  // Free-form provenance (trainer version, config name, episode, return).
  const nlohmann::json& info() const { return info_; }

 private:
  Policy(ObservationNormaliser normaliser, Mlp actor, ActionMap action_map,
         ActionMode action_mode, int decision_interval, nlohmann::json info);

  ObservationNormaliser normaliser_;
  Mlp actor_;
  ActionMap action_map_;
  ActionMode action_mode_;
  int decision_interval_;
  nlohmann::json info_;
};

}  // namespace aeropilot::nn
