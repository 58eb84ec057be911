// A trained actor as a self-contained policy: observation normalisation, the
// actor network (ReLU hidden layers, tanh output) and the action map, loaded
// from a checkpoint file or its bytes (format: docs/checkpoint-format.md).
//
// Contract:
//  - Act(raw observation) -> action in physical units. In gains mode the
//    observation is (alpha [rad], M, h [m]) and the action is
//    (K_DC, K_A, K_I, K_g); in fin mode the observation is
//    (alpha, q, M, h, a_z, a_ref) and the action is (delta_c [rad]).
//    The checkpoint carries the normalisation and the map; callers pass
//    exactly what the env server returns in EpisodeResult.observation and
//    send the result back as StepRequest.Item.action.
//  - Computation is in float32 (as training); results match the numpy
//    loader (client/python/aeropilot/policy.py) within 1e-5 relative.
//  - Load/FromBytes throw std::runtime_error (or std::invalid_argument) with
//    a message naming what is wrong; a Policy never exists half-built.
//  - A const Policy is safe to use from several threads at once.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "nn/action_map.h"
#include "nn/mlp.h"
#include "nn/observation_normaliser.h"
#include "nn/tensor_archive.h"

namespace aeropilot::nn {

inline constexpr char kPolicyKind[] = "aeropilot.policy";

class Policy {
 public:
  // `action_mode` is "gains" or "fin". Throws std::invalid_argument if the
  // sizes of the parts disagree or the actor's output is not tanh.
  Policy(ObservationNormaliser normaliser, Mlp actor, ActionMap action_map,
         std::string action_mode, nlohmann::json info = nlohmann::json::object());

  static Policy Load(const std::string& path);
  static Policy FromBytes(std::string_view bytes);
  // From an archive holding "actor/w<l>", "actor/b<l>" and metadata["policy"].
  static Policy FromArchive(const TensorArchive& archive);

  std::string ToBytes() const;
  void Save(const std::string& path) const;  // atomic (tmp + fsync + rename)
  // Adds the actor tensors and metadata["policy"] to `archive`.
  void AddTo(TensorArchive* archive) const;

  // One raw observation -> physical action. Throws std::invalid_argument if
  // the observation has the wrong length.
  std::vector<double> Act(std::span<const double> observation) const;
  // Batch form: observations (observation_size x n) -> actions (action_size x n).
  Eigen::MatrixXd ActBatch(const Eigen::MatrixXd& observations) const;
  // The actor's tanh output u in [-1, 1] for normalised inputs (training path).
  Eigen::MatrixXf Squashed(const Eigen::MatrixXd& observations) const;

  int observation_size() const { return actor_.input_size(); }
  int action_size() const { return actor_.output_size(); }
  const std::string& action_mode() const { return action_mode_; }
  const ObservationNormaliser& normaliser() const { return normaliser_; }
  const ActionMap& action_map() const { return action_map_; }
  const Mlp& actor() const { return actor_; }
  // Free-form provenance (trainer version, config name, episode, return).
  const nlohmann::json& info() const { return info_; }

 private:
  ObservationNormaliser normaliser_;
  Mlp actor_;
  ActionMap action_map_;
  std::string action_mode_;
  nlohmann::json info_;
};

}  // namespace aeropilot::nn
