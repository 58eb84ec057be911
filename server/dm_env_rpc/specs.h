// The action and observation specs of a world, from the sim's spaces
// (server/sim/action_space.h), and the step's actions and observations in
// their terms. Per action mode:
//   actions: one DOUBLE scalar per ActionSpace dimension, named after it
//     (gains: K_DC, K_A, K_I, K_g; fin: delta_c), min and max its bounds;
//   observations: one DOUBLE scalar per ObservationSpace dimension, named
//     after it (gains: alpha, mach, h; fin: alpha, q, mach, h, az, az_ref),
//     unbounded where the space is, then "reward" (a DOUBLE scalar).
// A spec's UID is its 1-based position in that order.
#pragma once

#include <cstdint>
#include <vector>

#include <absl/status/statusor.h>
#include <google/protobuf/map.h>
#include <google/protobuf/repeated_field.h>

#include "aeropilot/v1/env.pb.h"
#include "dm_env_rpc/v1/dm_env_rpc.pb.h"
#include "server/sim/episode_config.h"

namespace aeropilot::dm_env_rpc {

namespace proto = ::dm_env_rpc::v1;  // the generated protocol

using TensorMap = google::protobuf::Map<uint64_t, proto::Tensor>;
using Uids = google::protobuf::RepeatedField<uint64_t>;

// The specs of `mode` (built once per mode).
const proto::ActionObservationSpecs& SpecsFor(sim::ActionMode mode);

// The action vector of a step: every action present, each a DOUBLE scalar
// within its bounds (dm_env_rpc servers refuse out-of-range actions; the sim
// would clip them). INVALID_ARGUMENT naming the action otherwise.
absl::StatusOr<std::vector<double>> ReadActions(sim::ActionMode mode, const TensorMap& actions);

// INVALID_ARGUMENT naming the first requested UID that is no observation.
absl::Status CheckRequestedObservations(sim::ActionMode mode, const Uids& requested);

// The requested observations of `result` (observation and reward); repeated
// UIDs are answered once.
void FillObservations(sim::ActionMode mode, const Uids& requested, const v1::EpisodeResult& result,
                      TensorMap* out);

}  // namespace aeropilot::dm_env_rpc
