#include "server/dm_env_rpc/specs.h"

#include <cmath>
#include <string>

#include <absl/status/status.h>
#include <absl/strings/str_cat.h>
#include <absl/strings/str_join.h>

#include "server/dm_env_rpc/tensors.h"
#include "server/sim/action_space.h"

namespace aeropilot::dm_env_rpc {
namespace {

constexpr char kRewardName[] = "reward";  // the name DmEnvAdaptor reads the reward from

proto::TensorSpec ScalarSpec(const sim::Dimension& d) {
  proto::TensorSpec spec;
  spec.set_name(d.name);
  spec.set_dtype(proto::DOUBLE);
  if (std::isfinite(d.low)) spec.mutable_min()->mutable_doubles()->add_array(d.low);
  if (std::isfinite(d.high)) spec.mutable_max()->mutable_doubles()->add_array(d.high);
  return spec;
}

proto::ActionObservationSpecs BuildSpecs(sim::ActionMode mode) {
  proto::ActionObservationSpecs specs;
  uint64_t uid = 0;
  for (const sim::Dimension& d : sim::ActionSpace(mode)) {
    (*specs.mutable_actions())[++uid] = ScalarSpec(d);
  }
  uid = 0;
  for (const sim::Dimension& d : sim::ObservationSpace(mode)) {
    (*specs.mutable_observations())[++uid] = ScalarSpec(d);
  }
  proto::TensorSpec reward;
  reward.set_name(kRewardName);
  reward.set_dtype(proto::DOUBLE);
  (*specs.mutable_observations())[++uid] = reward;
  return specs;
}

// "1 K_DC, 2 K_A, ..." for error messages.
std::string UidList(const google::protobuf::Map<uint64_t, proto::TensorSpec>& specs) {
  std::vector<std::string> items;
  for (uint64_t uid = 1; uid <= specs.size(); ++uid) {
    items.push_back(absl::StrCat(uid, " ", specs.at(uid).name()));
  }
  return absl::StrJoin(items, ", ");
}

}  // namespace

const proto::ActionObservationSpecs& SpecsFor(sim::ActionMode mode) {
  static const proto::ActionObservationSpecs gains = BuildSpecs(sim::ActionMode::kGains);
  static const proto::ActionObservationSpecs fin = BuildSpecs(sim::ActionMode::kFin);
  return mode == sim::ActionMode::kFin ? fin : gains;
}

absl::StatusOr<std::vector<double>> ReadActions(sim::ActionMode mode, const TensorMap& actions) {
  const auto& specs = SpecsFor(mode).actions();
  for (const auto& [uid, tensor] : actions) {
    if (!specs.contains(uid)) {
      return absl::InvalidArgumentError(
          absl::StrCat("actions: ", uid, " is not an action UID (", UidList(specs), ")"));
    }
  }
  const auto space = sim::ActionSpace(mode);
  std::vector<double> values(space.size());
  for (size_t i = 0; i < space.size(); ++i) {
    const uint64_t uid = i + 1;
    const std::string field = absl::StrCat("actions[", uid, "] (", space[i].name, ")");
    const auto it = actions.find(uid);
    if (it == actions.end()) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": missing; every step after the first of a sequence sets all ", space.size(),
          " actions (", UidList(specs), ")"));
    }
    const absl::StatusOr<double> v = DoubleScalar(it->second, field);
    if (!v.ok()) return v.status();
    if (!(*v >= space[i].low && *v <= space[i].high)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": ", *v, " is outside [",
                                                     space[i].low, ", ", space[i].high, "]"));
    }
    values[i] = *v;
  }
  return values;
}

absl::Status CheckRequestedObservations(sim::ActionMode mode, const Uids& requested) {
  const auto& specs = SpecsFor(mode).observations();
  for (uint64_t uid : requested) {
    if (!specs.contains(uid)) {
      return absl::InvalidArgumentError(absl::StrCat("requested_observations: ", uid,
                                                     " is not an observation UID (",
                                                     UidList(specs), ")"));
    }
  }
  return absl::OkStatus();
}

void FillObservations(sim::ActionMode mode, const Uids& requested, const v1::EpisodeResult& result,
                      TensorMap* out) {
  const uint64_t reward_uid = sim::ObservationSpace(mode).size() + 1;
  for (uint64_t uid : requested) {
    const double value =
        uid == reward_uid ? result.reward() : result.observation(static_cast<int>(uid - 1));
    (*out)[uid] = PackDouble(value);
  }
}

}  // namespace aeropilot::dm_env_rpc
