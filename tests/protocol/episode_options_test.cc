// EpisodeOptions <-> sim::EpisodeRequest for every option of the sim's table,
// the resolved options, and the sim's part of GetSpec, without a server.
#include "server/protocol/episode_options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <google/protobuf/util/message_differencer.h>

#include "server/protocol/field_status.h"
#include "server/protocol/spec.h"
#include "server/sim/action_space.h"
#include "server/sim/constants.h"
#include "server/sim/options.h"

namespace aeropilot::protocol {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::util::MessageDifferencer;

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A valid value other than the default for the option `def`, set on `o`
// through reflection (so a table row without a proto field fails here).
void SetNonDefault(const sim::OptionDef& def, v1::EpisodeOptions* o) {
  const FieldDescriptor* f = o->GetDescriptor()->FindFieldByName(def.name);
  ASSERT_NE(f, nullptr) << def.name << " has no EpisodeOptions field";
  const auto* reflection = o->GetReflection();
  const double mid = 0.5 * def.min + 0.5 * def.max;  // inside the bounds, never a default
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      if (f->is_repeated()) {
        for (int i = 0; i < sim::kAeroCoefficientCount; ++i) {
          reflection->AddDouble(o, f, 0.7 + 0.05 * i);
        }
      } else {
        reflection->SetDouble(o, f, mid + 0.125);
      }
      break;
    case FieldDescriptor::CPPTYPE_UINT32:
      reflection->SetUInt32(o, f, static_cast<uint32_t>(def.min) + 3);
      break;
    case FieldDescriptor::CPPTYPE_UINT64:
      reflection->SetUInt64(o, f, 0x0123456789abcdefull);
      break;
    case FieldDescriptor::CPPTYPE_ENUM:
      reflection->SetEnumValue(o, f, static_cast<int>(def.max));  // the non-default one
      break;
    default:
      FAIL() << def.name << ": unexpected field type " << f->cpp_type_name();
  }
}

// Field f of a and b: both set with equal values (bit for bit).
bool SameField(const v1::EpisodeOptions& a, const v1::EpisodeOptions& b, const FieldDescriptor* f) {
  const auto* ra = a.GetReflection();
  const auto* rb = b.GetReflection();
  if (f->is_repeated()) {
    if (ra->FieldSize(a, f) != rb->FieldSize(b, f)) return false;
    for (int i = 0; i < ra->FieldSize(a, f); ++i) {
      if (!BitEqual(ra->GetRepeatedDouble(a, f, i), rb->GetRepeatedDouble(b, f, i))) return false;
    }
    return true;
  }
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return ra->HasField(a, f) && rb->HasField(b, f) &&
             BitEqual(ra->GetDouble(a, f), rb->GetDouble(b, f));
    case FieldDescriptor::CPPTYPE_UINT32:
      return ra->HasField(a, f) && rb->HasField(b, f) && ra->GetUInt32(a, f) == rb->GetUInt32(b, f);
    case FieldDescriptor::CPPTYPE_UINT64:
      return ra->HasField(a, f) && rb->HasField(b, f) && ra->GetUInt64(a, f) == rb->GetUInt64(b, f);
    case FieldDescriptor::CPPTYPE_ENUM:
      return ra->GetEnumValue(a, f) == rb->GetEnumValue(b, f);
    default:
      return false;
  }
}

TEST(EpisodeOptionsTest, TableAndProtoHaveTheSameOptions) {
  const auto* descriptor = v1::EpisodeOptions::descriptor();
  const auto defs = sim::EpisodeOptionDefs();
  ASSERT_EQ(descriptor->field_count(), static_cast<int>(defs.size()));
  for (size_t i = 0; i < defs.size(); ++i) {
    // The table is in field order: field number i + 1.
    EXPECT_EQ(descriptor->field(static_cast<int>(i))->name(), defs[i].name);
    EXPECT_EQ(descriptor->field(static_cast<int>(i))->number(), static_cast<int>(i) + 1);
  }
}

// Each option alone: proto -> request -> proto gives the message back, and
// the options in effect carry the value.
TEST(EpisodeOptionsTest, EveryOptionRoundTrips) {
  for (const sim::OptionDef& def : sim::EpisodeOptionDefs()) {
    SCOPED_TRACE(def.name);
    v1::EpisodeOptions sent;
    SetNonDefault(def, &sent);
    const absl::StatusOr<sim::EpisodeRequest> request = ToEpisodeRequest(sent);
    ASSERT_TRUE(request.ok()) << request.status();
    v1::EpisodeOptions back;
    FillEpisodeOptions(*request, &back);
    EXPECT_TRUE(MessageDifferencer::Equals(sent, back))
        << sent.ShortDebugString() << " vs " << back.ShortDebugString();

    const sim::EpisodeConfig config = sim::ResolveEpisodeConfig(*request, 5);
    v1::EpisodeOptions resolved;
    FillResolvedOptions(*request, config, &resolved);
    const FieldDescriptor* f = sent.GetDescriptor()->FindFieldByName(def.name);
    EXPECT_TRUE(SameField(sent, resolved, f)) << resolved.ShortDebugString();
  }
}

TEST(EpisodeOptionsTest, EverythingAtOnceRoundTrips) {
  v1::EpisodeOptions sent;
  for (const sim::OptionDef& def : sim::EpisodeOptionDefs()) SetNonDefault(def, &sent);
  const auto request = ToEpisodeRequest(sent);
  ASSERT_TRUE(request.ok()) << request.status();
  v1::EpisodeOptions back;
  FillEpisodeOptions(*request, &back);
  EXPECT_TRUE(MessageDifferencer::Equals(sent, back)) << back.ShortDebugString();
  v1::EpisodeOptions resolved;
  FillResolvedOptions(*request, sim::ResolveEpisodeConfig(*request, 0), &resolved);
  EXPECT_TRUE(MessageDifferencer::Equals(sent, resolved)) << resolved.ShortDebugString();
}

TEST(EpisodeOptionsTest, UnsetStaysUnsetAndResolvedFillsEveryDefault) {
  const auto request = ToEpisodeRequest(v1::EpisodeOptions{});
  ASSERT_TRUE(request.ok());
  v1::EpisodeOptions back;
  FillEpisodeOptions(*request, &back);
  EXPECT_EQ(back.ByteSizeLong(), 0u) << back.ShortDebugString();

  const sim::EpisodeConfig config = sim::ResolveEpisodeConfig(*request, 77);
  v1::EpisodeOptions resolved;
  FillResolvedOptions(*request, config, &resolved);
  EXPECT_EQ(resolved.seed(), 77u);
  EXPECT_TRUE(resolved.has_alpha0_deg() && resolved.has_mach0() && resolved.has_h0_m() &&
              resolved.has_command_mps2() && resolved.has_substeps() && resolved.has_max_steps());
  EXPECT_EQ(resolved.reward(), v1::REWARD_VARIANT_SHAPED);
  EXPECT_EQ(resolved.action_mode(), v1::ACTION_MODE_GAINS);
  EXPECT_EQ(resolved.aero_scale_size(), 9);
  EXPECT_EQ(resolved.max_steps(), 200u);
  // SPEC's divergence rule: no limit and no floor ("none": unset), -10.
  EXPECT_FALSE(resolved.has_alpha_limit_deg());
  EXPECT_FALSE(resolved.has_reward_floor());
  EXPECT_EQ(resolved.diverged_step_reward(), -10.0);
}

// Bad values name the field (callers add the path with PrefixField).
TEST(EpisodeOptionsTest, BadValuesNameTheField) {
  struct Case {
    void (*edit)(v1::EpisodeOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](v1::EpisodeOptions* o) { o->set_reward(static_cast<v1::RewardVariant>(7)); },
       "reward: 7 is not a RewardVariant (0 unspecified, 1 shaped, 2 unshaped)"},
      {[](v1::EpisodeOptions* o) { o->set_action_mode(static_cast<v1::ActionMode>(-1)); },
       "action_mode: -1 is not an ActionMode (0 unspecified, 1 gains, 2 fin)"},
      {[](v1::EpisodeOptions* o) { o->add_aero_scale(1.0); },
       "aero_scale: 1 factors given, expected 0 or 9 (a_a a_n b_n c_n d_n a_m b_m c_m d_m)"},
      {[](v1::EpisodeOptions* o) {
         for (int i = 0; i < 10; ++i) o->add_aero_scale(1.0);
       },
       "aero_scale: 10 factors given, expected 0 or 9 (a_a a_n b_n c_n d_n a_m b_m c_m d_m)"},
      {[](v1::EpisodeOptions* o) { o->set_alpha_limit_deg(0.5); },
       "alpha_limit_deg: 0.5 is outside [1, 180]"},
      {[](v1::EpisodeOptions* o) { o->set_reward_floor(std::nan("")); },
       "reward_floor: must be finite, got nan"},
      {[](v1::EpisodeOptions* o) { o->set_diverged_step_reward(1.0); },
       "diverged_step_reward: 1 is outside [-1000000, 0]"},
      {[](v1::EpisodeOptions* o) { o->set_substeps(0); }, "substeps: 0 is outside [1, 1000]"},
  };
  for (const Case& c : cases) {
    v1::EpisodeOptions o;
    c.edit(&o);
    const auto r = ToEpisodeRequest(o);
    ASSERT_FALSE(r.ok()) << c.message;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status().message(), c.message);
    const absl::Status prefixed = PrefixField("episodes[3].options", r.status());
    EXPECT_EQ(prefixed.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(prefixed.message(), std::string("episodes[3].options.") + c.message);
  }
  EXPECT_TRUE(PrefixField("x", absl::OkStatus()).ok());
  EXPECT_EQ(PrefixField("", absl::NotFoundError("a: b")).message(), "a: b");
  EXPECT_EQ(ItemPath("steps", 12), "steps[12]");
}

// GetSpec's options are the sim's table, +-inf "none" defaults and NaN
// "drawn" defaults included, and survive the wire.
TEST(SpecTest, PublishesTheSimsTablesAndSurvivesTheWire) {
  v1::GetSpecResponse built;
  FillSimSpec(&built);
  std::string bytes;
  ASSERT_TRUE(built.SerializeToString(&bytes));
  v1::GetSpecResponse spec;
  ASSERT_TRUE(spec.ParseFromString(bytes));
  const auto defs = sim::EpisodeOptionDefs();
  ASSERT_EQ(spec.options_size(), static_cast<int>(defs.size()));
  for (int i = 0; i < spec.options_size(); ++i) {
    const auto& o = spec.options(i);
    SCOPED_TRACE(o.name());
    EXPECT_EQ(o.name(), defs[i].name);
    EXPECT_EQ(o.unit(), defs[i].unit);
    EXPECT_EQ(o.description(), defs[i].description);
    EXPECT_TRUE(BitEqual(o.default_value(), defs[i].default_value) ||
                (std::isnan(o.default_value()) && std::isnan(defs[i].default_value)));
    EXPECT_TRUE(BitEqual(o.min(), defs[i].min));
    EXPECT_TRUE(BitEqual(o.max(), defs[i].max));
  }
  const auto find = [&](const std::string& name) {
    for (const auto& o : spec.options()) {
      if (o.name() == name) return o;
    }
    ADD_FAILURE() << name << " not published";
    return v1::OptionSpec{};
  };
  EXPECT_EQ(find("alpha_limit_deg").default_value(), std::numeric_limits<double>::infinity());
  EXPECT_EQ(find("alpha_limit_deg").min(), 1.0);
  EXPECT_EQ(find("alpha_limit_deg").max(), 180.0);
  EXPECT_EQ(find("reward_floor").default_value(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(find("reward_floor").min(), -1e6);
  EXPECT_EQ(find("reward_floor").max(), 0.0);
  EXPECT_EQ(find("diverged_step_reward").default_value(), -10.0);
  EXPECT_TRUE(std::isnan(find("alpha0_deg").default_value()));

  EXPECT_EQ(spec.dt(), sim::kControlDt);
  EXPECT_EQ(spec.episode_steps(), static_cast<uint32_t>(sim::kEpisodeSteps));
  const auto gains = sim::ActionSpace(sim::ActionMode::kGains);
  ASSERT_EQ(spec.action_gains().dims_size(), static_cast<int>(gains.size()));
  for (size_t i = 0; i < gains.size(); ++i) {
    EXPECT_EQ(spec.action_gains().dims(static_cast<int>(i)).name(), gains[i].name);
    EXPECT_EQ(spec.action_gains().dims(static_cast<int>(i)).high(), gains[i].high);
  }
  EXPECT_EQ(spec.observation_gains().dims_size(), 3);
  EXPECT_EQ(spec.observation_fin().dims_size(), 6);
  EXPECT_EQ(spec.action_fin().dims_size(), 1);
  EXPECT_FALSE(spec.has_limits());  // the server's own
  EXPECT_EQ(spec.server_version(), "");
}

}  // namespace
}  // namespace aeropilot::protocol
