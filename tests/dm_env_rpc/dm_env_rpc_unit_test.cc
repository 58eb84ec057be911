// The dm_env_rpc transport's mapping onto the env core, without gRPC: the
// tensor rules, every sim option as a world setting, and one stream's worlds,
// sequences and states over an in-process EnvCore.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "server/dm_env_rpc/environment_stream.h"
#include "server/dm_env_rpc/specs.h"
#include "server/dm_env_rpc/tensors.h"
#include "server/dm_env_rpc/world_settings.h"
#include "server/env/env_core.h"
#include "server/sim/action_space.h"
#include "server/sim/options.h"

namespace aeropilot::dm_env_rpc {
namespace {

using google::protobuf::FieldDescriptor;

proto::Tensor Doubles(std::vector<double> values, std::vector<int> shape = {}) {
  proto::Tensor t;
  for (double v : values) t.mutable_doubles()->add_array(v);
  for (int d : shape) t.add_shape(d);
  return t;
}

proto::Tensor Int64(int64_t v) {
  proto::Tensor t;
  t.mutable_int64s()->add_array(v);
  return t;
}

proto::Tensor String(const std::string& s) {
  proto::Tensor t;
  t.mutable_strings()->add_array(s);
  return t;
}

TEST(DmEnvRpcTensors, ShapeRules) {
  EXPECT_EQ(*ElementCount(Doubles({1}), "x"), 1);
  EXPECT_EQ(*ElementCount(Doubles({1, 2, 3, 4, 5, 6}, {2, -1}), "x"), 6);
  EXPECT_EQ(*ElementCount(Doubles({7}, {2, 2}), "x"), 4);  // broadcast
  EXPECT_EQ(*RealElements(Doubles({7}, {2, 2}), "x"), (std::vector<double>{7, 7, 7, 7}));
  const auto scalar_of_two = ElementCount(Doubles({1, 2}), "x");
  EXPECT_EQ(scalar_of_two.status().message(),
            "x: a scalar (shape []) holds exactly 1 element, the doubles payload has 2");
  EXPECT_FALSE(ElementCount(Doubles({1, 2, 3, 4, 5}, {2, -1}), "x").ok());
  EXPECT_FALSE(ElementCount(Doubles({1, 2, 3}, {2, 2}), "x").ok());
  EXPECT_EQ(ElementCount(Doubles({1, 2}, {-1, -1}), "x").status().message(),
            "x: shape [-1, -1]: at most one dimension may be variable (negative)");
}

TEST(DmEnvRpcTensors, ScalarsOfEachKind) {
  EXPECT_EQ(*UnsignedScalar(Int64(5), "n"), 5u);
  EXPECT_EQ(UnsignedScalar(Int64(-1), "n").status().message(), "n: must be >= 0, got -1");
  EXPECT_EQ(UnsignedScalar(Doubles({2.5}), "n").status().message(),
            "n: expected an integer, got a doubles tensor");
  EXPECT_EQ(*StringScalar(String("fin"), "s"), "fin");
  EXPECT_EQ(*DoubleScalar(Doubles({0.5}), "a"), 0.5);
  EXPECT_EQ(DoubleScalar(Doubles({0.5}, {1}), "a").status().message(),
            "a: shape [1], expected a scalar (shape [])");
  proto::Tensor f;
  f.mutable_floats()->add_array(0.5f);
  EXPECT_EQ(DoubleScalar(f, "a").status().message(),
            "a: expected dtype DOUBLE (a doubles payload), got floats");
}

// A tensor holding `value` of the kind the option's EpisodeOptions field takes.
proto::Tensor SettingOf(const sim::OptionDef& def, double value) {
  const FieldDescriptor* f = v1::EpisodeOptions::descriptor()->FindFieldByName(def.name);
  if (f->is_repeated()) return Doubles({value}, {sim::kAeroCoefficientCount});
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) return Doubles({value});
  return Int64(static_cast<int64_t>(value));
}

TEST(DmEnvRpcSettings, EveryOptionOfTheSimIsASettingWithItsBounds) {
  for (const sim::OptionDef& def : sim::EpisodeOptionDefs()) {
    SCOPED_TRACE(def.name);
    const FieldDescriptor* f = v1::EpisodeOptions::descriptor()->FindFieldByName(def.name);
    ASSERT_NE(f, nullptr) << "option without an EpisodeOptions field";
    Settings settings;
    settings[def.name] = SettingOf(def, def.min);
    const absl::StatusOr<v1::EpisodeOptions> options = MergeSettings({}, settings);
    ASSERT_TRUE(options.ok()) << options.status();
    const auto& r = *options->GetReflection();
    if (f->is_repeated()) {
      EXPECT_EQ(r.FieldSize(*options, f), sim::kAeroCoefficientCount);
    } else {
      EXPECT_TRUE(r.HasField(*options, f));
    }
    if (def.max < 1e9) {  // beyond the upper bound is refused, naming the setting
      settings[def.name] = SettingOf(def, def.max + 1);
      const auto bad = MergeSettings({}, settings);
      EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
      EXPECT_EQ(bad.status().message().rfind(std::string("settings.") + def.name, 0), 0u)
          << bad.status();
    }
  }
}

TEST(DmEnvRpcSettings, EnumsByNameAndUnknownSettings) {
  Settings settings;
  settings["action_mode"] = String("fin");
  settings["reward"] = String("unshaped");
  const auto options = MergeSettings({}, settings);
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->action_mode(), v1::ACTION_MODE_FIN);
  EXPECT_EQ(options->reward(), v1::REWARD_VARIANT_UNSHAPED);
  EXPECT_EQ(ActionModeOf(*options), sim::ActionMode::kFin);
  EXPECT_EQ(ActionModeOf({}), sim::ActionMode::kGains);
  settings["action_mode"] = String("unspecified");  // the zero value is no name
  EXPECT_EQ(MergeSettings({}, settings).status().message(),
            "settings.action_mode: 'unspecified' is not one of gains, fin (ActionMode)");
  Settings unknown;
  unknown["wind"] = Doubles({1});
  EXPECT_EQ(MergeSettings({}, unknown).status().message().rfind("settings.wind: unknown", 0), 0u);
}

TEST(DmEnvRpcSpecs, FromTheSimSpaces) {
  for (sim::ActionMode mode : {sim::ActionMode::kGains, sim::ActionMode::kFin}) {
    const auto& specs = SpecsFor(mode);
    const auto actions = sim::ActionSpace(mode);
    const auto observations = sim::ObservationSpace(mode);
    ASSERT_EQ(specs.actions_size(), static_cast<int>(actions.size()));
    ASSERT_EQ(specs.observations_size(), static_cast<int>(observations.size()) + 1);
    for (size_t i = 0; i < actions.size(); ++i) {
      const auto& s = specs.actions().at(i + 1);
      EXPECT_EQ(s.name(), actions[i].name);
      EXPECT_EQ(s.dtype(), proto::DOUBLE);
      EXPECT_EQ(s.min().doubles().array(0), actions[i].low);
      EXPECT_EQ(s.max().doubles().array(0), actions[i].high);
    }
    for (size_t i = 0; i < observations.size(); ++i) {
      const auto& s = specs.observations().at(i + 1);
      EXPECT_EQ(s.name(), observations[i].name);
      EXPECT_EQ(s.min().doubles().array(0), observations[i].low);
      EXPECT_EQ(s.max().doubles().array(0), observations[i].high);
    }
    const auto& reward = specs.observations().at(observations.size() + 1);
    EXPECT_EQ(reward.name(), "reward");
    EXPECT_FALSE(reward.has_min());  // unbounded
  }
}

class DmEnvRpcStream : public ::testing::Test {
 protected:
  static env::EnvServerConfig Config() {
    env::EnvServerConfig c;
    c.threads = 1;
    c.limits.max_episodes_per_session = 2;
    return c;
  }

  proto::EnvironmentResponse Send(const proto::EnvironmentRequest& request) {
    proto::EnvironmentResponse response;
    stream_.Answer(request, &response);
    return response;
  }
  std::string Create(Settings settings) {
    proto::EnvironmentRequest r;
    *r.mutable_create_world()->mutable_settings() = std::move(settings);
    const auto response = Send(r);
    EXPECT_TRUE(response.has_create_world()) << response.DebugString();
    return response.create_world().world_name();
  }
  proto::EnvironmentResponse Join(const std::string& world) {
    proto::EnvironmentRequest r;
    r.mutable_join_world()->set_world_name(world);
    return Send(r);
  }
  proto::EnvironmentResponse Destroy(const std::string& world) {
    proto::EnvironmentRequest r;
    r.mutable_destroy_world()->set_world_name(world);
    return Send(r);
  }
  // A gains step asking for alpha (uid 1) and the reward (uid 4).
  proto::StepResponse Step(double k_i = 5.0) {
    proto::EnvironmentRequest r;
    auto* step = r.mutable_step();
    const double gains[] = {1.2, 0.01, k_i, -0.25};
    for (uint64_t uid = 1; uid <= 4; ++uid) {
      (*step->mutable_actions())[uid] = PackDouble(gains[uid - 1]);
    }
    step->add_requested_observations(1);
    step->add_requested_observations(4);
    const auto response = Send(r);
    EXPECT_TRUE(response.has_step()) << response.DebugString();
    return response.step();
  }
  static Settings Start(int max_steps) {
    Settings s;
    s["alpha0_deg"] = Doubles({0});
    s["mach0"] = Doubles({3});
    s["h0_m"] = Doubles({10000});
    s["max_steps"] = Int64(max_steps);
    return s;
  }

  env::EnvCore core_{Config()};
  EnvironmentStream stream_{core_};
};

TEST_F(DmEnvRpcStream, SequencesMapTruncationToInterruptedAndStartAnew) {
  const std::string world = Create(Start(3));
  EXPECT_EQ(core_.live_episodes(), 1u);
  ASSERT_TRUE(Join(world).has_join_world());
  const auto first = Step(1e9);  // begins the sequence: the (bad) actions are ignored
  EXPECT_EQ(first.state(), proto::RUNNING);
  EXPECT_EQ(first.observations().at(1).doubles().array(0), 0.0);
  EXPECT_EQ(first.observations().at(4).doubles().array(0), 0.0);
  EXPECT_EQ(Step().state(), proto::RUNNING);
  EXPECT_EQ(Step().state(), proto::RUNNING);
  const auto last = Step();
  EXPECT_EQ(last.state(), proto::INTERRUPTED);
  EXPECT_NE(last.observations().at(4).doubles().array(0), 0.0);
  const auto again = Step();
  EXPECT_EQ(again.state(), proto::RUNNING);
  EXPECT_EQ(again.observations().at(1).doubles().array(0), 0.0);  // a new episode
}

TEST_F(DmEnvRpcStream, DivergenceIsTerminated) {
  Settings s = Start(1000);
  s["alpha_limit_deg"] = Doubles({1.0});
  ASSERT_TRUE(Join(Create(s)).has_join_world());
  Step();
  int steps = 0;
  proto::StepResponse r;
  do {
    r = Step();
    ++steps;
  } while (r.state() == proto::RUNNING && steps < 1000);
  EXPECT_EQ(r.state(), proto::TERMINATED);
  EXPECT_LT(steps, 1000);
}

TEST_F(DmEnvRpcStream, ErrorsChangeNothingAndLimitsAndEndApply) {
  const std::string world = Create({});
  ASSERT_TRUE(Join(world).has_join_world());
  const auto destroy = Destroy(world);
  EXPECT_EQ(destroy.error().code(), static_cast<int>(absl::StatusCode::kFailedPrecondition));
  Step();
  proto::EnvironmentRequest bad;
  (*bad.mutable_step()->mutable_actions())[3] = PackDouble(150);
  const auto refused = Send(bad);
  EXPECT_EQ(refused.error().code(), static_cast<int>(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(refused.error().message().rfind("actions[1] (K_DC): missing", 0), 0u)
      << refused.error().message();
  Create({});
  const auto third = Send([] {
    proto::EnvironmentRequest r;
    r.mutable_create_world();
    return r;
  }());
  EXPECT_EQ(third.error().code(), static_cast<int>(absl::StatusCode::kResourceExhausted));
  EXPECT_EQ(core_.live_episodes(), 2u);
  stream_.End();
  EXPECT_EQ(core_.live_episodes(), 0u);
}

}  // namespace
}  // namespace aeropilot::dm_env_rpc
