#include "server/protocol/spec.h"

#include <span>

#include "server/sim/action_space.h"
#include "server/sim/constants.h"
#include "server/sim/options.h"

namespace aeropilot::protocol {
namespace {

void FillSpace(std::span<const sim::Dimension> dims, v1::SpaceSpec* out) {
  for (const auto& d : dims) {
    auto* b = out->add_dims();
    b->set_name(d.name);
    b->set_unit(d.unit);
    b->set_low(d.low);
    b->set_high(d.high);
  }
}

}  // namespace

void FillSimSpec(v1::GetSpecResponse* spec) {
  FillSpace(sim::ObservationSpace(sim::ActionMode::kGains), spec->mutable_observation_gains());
  FillSpace(sim::ActionSpace(sim::ActionMode::kGains), spec->mutable_action_gains());
  FillSpace(sim::ObservationSpace(sim::ActionMode::kFin), spec->mutable_observation_fin());
  FillSpace(sim::ActionSpace(sim::ActionMode::kFin), spec->mutable_action_fin());
  spec->set_dt(sim::kControlDt);
  spec->set_episode_steps(sim::kEpisodeSteps);
  for (const auto& def : sim::EpisodeOptionDefs()) {
    auto* o = spec->add_options();
    o->set_name(def.name);
    o->set_unit(def.unit);
    o->set_description(def.description);
    o->set_default_value(def.default_value);
    o->set_min(def.min);
    o->set_max(def.max);
  }
}

}  // namespace aeropilot::protocol
