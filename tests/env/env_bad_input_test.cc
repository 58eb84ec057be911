// Every malformed request of docs/bad-input.md (env part): its status code,
// the field named in the message, the server still serving and the other
// episodes untouched (bad batches are all-or-nothing). Plus the limits and
// the idle expiry of unary episodes.
#include <cmath>
#include <functional>
#include <limits>

#include <grpcpp/generic/generic_stub.h>

#include "tests/env/env_test_util.h"

namespace aeropilot::env::testing {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct BadStep {
  const char* name;
  // Builds the bad request (in the item form; the columnar runs pack it with
  // ToColumns) from a live gains episode, a live fin episode and a finished
  // (truncated) gains episode.
  std::function<v1::StepRequest(uint64_t gains, uint64_t fin, uint64_t done)> make;
  grpc::StatusCode code;
  const char* field;         // must appear in the message (item form); nullptr: columns only
  const char* column_field;  // the same for the columnar form; nullptr: items only
};

class EnvBadInput : public ::testing::Test {
 protected:
  EnvBadInput() : t_(Config()) {
    v1::ResetRequest req;
    *req.add_episodes()->mutable_options() = Options(1);
    auto* fin = req.add_episodes()->mutable_options();
    *fin = Options(2);
    fin->set_action_mode(v1::ACTION_MODE_FIN);
    auto* short_one = req.add_episodes()->mutable_options();
    *short_one = Options(3);
    short_one->set_max_steps(1);
    auto* bystander = req.add_episodes()->mutable_options();
    *bystander = Options(4);
    const auto ids = ResetOk(t_.stub(), req);
    gains_ = ids[0];
    fin_ = ids[1];
    done_ = ids[2];
    bystander_ = ids[3];
    EXPECT_TRUE(StepOk(t_.stub(), StepAll({done_})).results(0).truncated());
  }

  static EnvServerConfig Config() {
    EnvServerConfig c = TestConfig();
    c.limits.max_batch = 8;
    c.limits.max_episodes = 10;
    c.limits.max_episodes_per_session = 6;
    return c;
  }

  // The server serves and nothing else changed: the three live episodes are
  // still at step 0 (bad batches step nothing) and the count is the same.
  void ExpectUntouched(const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_TRUE(t_.Serving());
    const auto st = t_.Stats();
    EXPECT_EQ(st.live_episodes(), 4u);
    v1::StepRequest probe = StepAll({gains_, bystander_});
    auto* f = probe.add_steps();
    f->set_episode_id(fin_);
    f->add_action(0.01);
    const auto r = StepOk(t_.stub(), probe);
    ASSERT_EQ(r.results_size(), 3);
    for (const auto& e : r.results()) EXPECT_EQ(e.state().step(), 1u) << e.episode_id();
    // Back to step 0 for the next case.
    v1::ResetRequest again;
    for (uint64_t id : {gains_, bystander_}) {
      auto* item = again.add_episodes();
      item->set_episode_id(id);
      *item->mutable_options() = Options(id == gains_ ? 1 : 4);
    }
    auto* fi = again.add_episodes();
    fi->set_episode_id(fin_);
    *fi->mutable_options() = Options(2);
    fi->mutable_options()->set_action_mode(v1::ACTION_MODE_FIN);
    ResetOk(t_.stub(), again);
  }

  static void ExpectStatus(const grpc::Status& s, grpc::StatusCode code, const std::string& field) {
    EXPECT_EQ(s.error_code(), code) << s.error_message();
    EXPECT_NE(s.error_message().find(field), std::string::npos)
        << "message '" << s.error_message() << "' does not name " << field;
  }

  TestServer t_;
  uint64_t gains_ = 0, fin_ = 0, done_ = 0, bystander_ = 0;
};

// The bad-input table through both wire forms (env.proto: per-episode items
// and columns): the same rules and codes, each form naming its own fields.
class EnvBadInputForms : public EnvBadInput, public ::testing::WithParamInterface<Form> {
 protected:
  bool columnar() const { return GetParam() == Form::kColumns; }
};

INSTANTIATE_TEST_SUITE_P(BothForms, EnvBadInputForms,
                         ::testing::Values(Form::kItems, Form::kColumns), FormName);

TEST_P(EnvBadInputForms, StepRequests) {
  using C = grpc::StatusCode;
  const auto with_action = [](uint64_t id, std::vector<double> a) {
    v1::StepRequest r;
    auto* s = r.add_steps();
    s->set_episode_id(id);
    for (double v : a) s->add_action(v);
    return r;
  };
  // The bystander rides along first in most batches: all-or-nothing.
  const auto after_good = [this](v1::StepRequest bad) {
    v1::StepRequest r = StepAll({bystander_});
    for (const auto& s : bad.steps()) *r.add_steps() = s;
    return r;
  };
  const std::vector<BadStep> cases = {
      {"three gains", [&](auto g, auto, auto) { return after_good(with_action(g, {1, 0.01, 5})); },
       C::INVALID_ARGUMENT, "steps[1].action: expected 4 values",
       "columns.actions: 56 bytes is not 2 rows x 4 columns of float64"},
      {"five gains",
       [&](auto g, auto, auto) { return after_good(with_action(g, {1, 0.01, 5, -0.2, 1})); },
       C::INVALID_ARGUMENT, "steps[1].action", "columns.actions: 72 bytes is not 2 rows x 4"},
      {"no action", [&](auto g, auto, auto) { return after_good(with_action(g, {})); },
       C::INVALID_ARGUMENT, "steps[1].action", "columns.actions: 32 bytes is not 2 rows x 4"},
      {"fin episode given gains",
       [&](auto, auto f, auto) { return after_good(with_action(f, {1, 0.01, 5, -0.2})); },
       C::INVALID_ARGUMENT, "steps[1].action: expected 1 values",
       "is fin-mode (1 action), batch action_dim 4"},
      {"NaN gain",
       [&](auto g, auto, auto) { return after_good(with_action(g, {1, 0.01, kNaN, -0.2})); },
       C::INVALID_ARGUMENT, "steps[1].action[2] (K_I): must be finite",
       "columns.actions[1][2]: nan is not finite (K_I"},
      {"infinite gain",
       [&](auto g, auto, auto) { return after_good(with_action(g, {kInf, 0.01, 5, -0.2})); },
       C::INVALID_ARGUMENT, "steps[1].action[0] (K_DC)", "columns.actions[1][0]: inf is not finite"},
      {"-inf fin", [&](auto, auto f, auto) { return after_good(with_action(f, {-kInf})); },
       C::INVALID_ARGUMENT, "steps[1].action[0] (delta_c)", nullptr},
      {"-inf fin alone", [&](auto, auto f, auto) { return with_action(f, {-kInf}); },
       C::INVALID_ARGUMENT, "steps[0].action[0] (delta_c)",
       "columns.actions[0][0]: -inf is not finite (delta_c"},
      {"unknown id", [&](auto, auto, auto) { return after_good(StepAll({123456789})); },
       C::NOT_FOUND, "steps[1].episode_id: episode 123456789 not found",
       "columns.episode_ids[1]: episode 123456789 not found"},
      {"id 0", [&](auto, auto, auto) { return after_good(StepAll({0})); }, C::NOT_FOUND,
       "steps[1].episode_id", "columns.episode_ids[1]: episode 0 not found"},
      {"stale generation",
       [&](auto g, auto, auto) { return after_good(StepAll({g + (uint64_t{5} << 32)})); },
       C::NOT_FOUND, "steps[1].episode_id", "columns.episode_ids[1]: episode"},
      {"duplicate id",
       [&](auto g, auto, auto) { return StepAll({g, bystander_, g}); }, C::INVALID_ARGUMENT,
       "steps[2].episode_id: episode", "columns.episode_ids[2]: episode"},
      {"truncated episode", [&](auto, auto, auto d) { return after_good(StepAll({d})); },
       C::FAILED_PRECONDITION, "steps[1].episode_id", "columns.episode_ids[1]: episode"},
      {"empty batch", [&](auto, auto, auto) { return v1::StepRequest{}; }, C::INVALID_ARGUMENT,
       "steps: empty", "columns.episode_ids: empty batch"},
      {"batch over the limit",
       [&](auto g, auto, auto) {
         std::vector<uint64_t> many(9, g);
         return StepAll(many);
       },
       C::RESOURCE_EXHAUSTED, "steps: 9 items exceed the batch limit of 8",
       "columns.episode_ids: 9 rows exceed the batch limit of 8"},
  };
  for (const auto& c : cases) {
    const char* field = columnar() ? c.column_field : c.field;
    if (field == nullptr) continue;
    SCOPED_TRACE(c.name);
    const v1::StepRequest items = c.make(gains_, fin_, done_);
    const grpc::Status s = StepStatus(t_.stub(), InForm(items, GetParam()));
    ExpectStatus(s, c.code, field);
    ExpectUntouched(c.name);
  }
}

// What only the columnar form can get wrong: the packing of its arrays.
TEST_F(EnvBadInput, StepColumnShapes) {
  using C = grpc::StatusCode;
  const auto columns = [](std::vector<uint64_t> ids, uint32_t dim, std::vector<double> actions) {
    v1::StepRequest r;
    r.mutable_columns()->set_episode_ids(Packed(ids));
    r.mutable_columns()->set_action_dim(dim);
    r.mutable_columns()->set_actions(Packed(actions));
    return r;
  };
  const std::vector<double> two_rows = {1.2, 0.01, 5, -0.25, 1.2, 0.01, 5, -0.25};
  struct Case {
    const char* name;
    v1::StepRequest request;
    grpc::StatusCode code;
    std::string message;  // the whole message
  };
  std::vector<Case> cases = {
      {"ids not whole uint64s",
       [&] {
         v1::StepRequest r = columns({bystander_, gains_}, 4, two_rows);
         r.mutable_columns()->mutable_episode_ids()->resize(12);
         return r;
       }(),
       C::INVALID_ARGUMENT,
       "columns.episode_ids: 12 bytes is not a whole number of uint64 (8 bytes each)"},
      {"fewer action rows than ids",
       columns({bystander_, gains_, fin_}, 4, two_rows), C::INVALID_ARGUMENT,
       "columns.actions: 64 bytes is not 3 rows x 4 columns of float64"},
      {"action_dim 3", columns({bystander_, gains_}, 3, {1, 2, 3, 4, 5, 6}), C::INVALID_ARGUMENT,
       "columns.action_dim: 3 is not an action size (4 (gains) or 1 (fin))"},
      {"action_dim 0", columns({bystander_}, 0, {}), C::INVALID_ARGUMENT,
       "columns.action_dim: 0 is not an action size (4 (gains) or 1 (fin))"},
      {"gains episode in a fin batch", columns({fin_, gains_}, 1, {0.01, 0.02}),
       C::INVALID_ARGUMENT,
       "columns.episode_ids[1]: episode " + std::to_string(gains_) +
           " is gains-mode (4 actions), batch action_dim 1"},
      {"both forms",
       [&] {
         v1::StepRequest r = columns({bystander_}, 4, {1.2, 0.01, 5, -0.25});
         *r.add_steps() = StepAll({gains_}).steps(0);
         return r;
       }(),
       C::INVALID_ARGUMENT,
       "steps, columns: both set (a request is either per-episode items or columns)"},
      {"NaN in the last row",
       columns({bystander_, gains_, fin_}, 4, {1, 0.01, 5, 0, 1, 0.01, 5, 0, 1, kNaN, 5, 0}),
       C::INVALID_ARGUMENT,
       "columns.actions[2][1]: nan is not finite (K_A; every action entry must be finite)"},
      {"duplicate, whole message", columns({gains_, bystander_, gains_}, 4, [&] {
         std::vector<double> a = two_rows;
         a.insert(a.end(), two_rows.begin(), two_rows.begin() + 4);
         return a;
       }()),
       C::INVALID_ARGUMENT,
       "columns.episode_ids[2]: episode " + std::to_string(gains_) +
           " appears more than once in the batch (also columns.episode_ids[0]); each episode "
           "at most once per request"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const grpc::Status s = StepStatus(t_.stub(), c.request);
    EXPECT_EQ(s.error_code(), c.code) << s.error_message();
    EXPECT_EQ(s.error_message(), c.message);
    ExpectUntouched(c.name);
  }
}

// An item-form field path in the columnar form, as ToColumns packs the
// request: "episodes[1].options.x" -> "columns.per_episode_options[1].x",
// "episodes[1].episode_id" -> "columns.episode_ids[1]", "episodes: ..." ->
// "columns.episode_ids: ...", "items exceed" -> "rows exceed".
std::string ColumnPath(std::string field) {
  const auto replace = [&](const std::string& from, const std::string& to) {
    if (const size_t at = field.find(from); at != std::string::npos) field.replace(at, from.size(), to);
  };
  if (field.rfind("episodes[", 0) == 0) {
    const size_t close = field.find(']');
    const std::string index = field.substr(9, close - 9);
    const std::string rest = field.substr(close + 1);
    if (rest.rfind(".options", 0) == 0) return "columns.per_episode_options[" + index + "]" + rest.substr(8);
    if (rest.rfind(".episode_id", 0) == 0) return "columns.episode_ids[" + index + "]" + rest.substr(11);
  }
  replace("episodes:", "columns.episode_ids:");
  replace("items exceed", "rows exceed");
  return field;
}

TEST_P(EnvBadInputForms, ResetRequests) {
  using C = grpc::StatusCode;
  struct Case {
    const char* name;
    std::function<void(v1::EpisodeOptions*)> edit;
    const char* field;
  };
  const std::vector<Case> option_cases = {
      {"alpha0 above 20 deg", [](auto* o) { o->set_alpha0_deg(25); },
       "episodes[1].options.alpha0_deg: 25 is outside [-20, 20]"},
      {"alpha0 NaN", [](auto* o) { o->set_alpha0_deg(kNaN); },
       "episodes[1].options.alpha0_deg: must be finite"},
      {"mach0 below 2", [](auto* o) { o->set_mach0(1.5); }, "episodes[1].options.mach0"},
      {"mach0 inf", [](auto* o) { o->set_mach0(kInf); }, "episodes[1].options.mach0"},
      {"h0 negative", [](auto* o) { o->set_h0_m(-1); }, "episodes[1].options.h0_m"},
      {"command NaN", [](auto* o) { o->set_command_mps2(kNaN); },
       "episodes[1].options.command_mps2"},
      {"command huge", [](auto* o) { o->set_command_mps2(1e6); },
       "episodes[1].options.command_mps2"},
      {"substeps 0", [](auto* o) { o->set_substeps(0); },
       "episodes[1].options.substeps: 0 is outside [1, 1000]"},
      {"substeps 1001", [](auto* o) { o->set_substeps(1001); }, "episodes[1].options.substeps"},
      {"max_steps 0", [](auto* o) { o->set_max_steps(0); }, "episodes[1].options.max_steps"},
      {"alpha limit below 1 deg", [](auto* o) { o->set_alpha_limit_deg(0.5); },
       "episodes[1].options.alpha_limit_deg: 0.5 is outside [1, 180]"},
      {"alpha limit above 180 deg", [](auto* o) { o->set_alpha_limit_deg(200); },
       "episodes[1].options.alpha_limit_deg: 200 is outside [1, 180]"},
      {"alpha limit inf", [](auto* o) { o->set_alpha_limit_deg(kInf); },
       "episodes[1].options.alpha_limit_deg: must be finite, got inf"},
      {"reward floor positive", [](auto* o) { o->set_reward_floor(1); },
       "episodes[1].options.reward_floor: 1 is outside [-1000000, 0]"},
      {"reward floor -inf", [](auto* o) { o->set_reward_floor(-kInf); },
       "episodes[1].options.reward_floor: must be finite, got -inf"},
      {"diverged step reward positive", [](auto* o) { o->set_diverged_step_reward(10); },
       "episodes[1].options.diverged_step_reward: 10 is outside [-1000000, 0]"},
      {"diverged step reward NaN", [](auto* o) { o->set_diverged_step_reward(kNaN); },
       "episodes[1].options.diverged_step_reward: must be finite, got nan"},
      {"reward 7", [](auto* o) { o->set_reward(static_cast<v1::RewardVariant>(7)); },
       "episodes[1].options.reward: 7 is not a RewardVariant"},
      {"action_mode -1", [](auto* o) { o->set_action_mode(static_cast<v1::ActionMode>(-1)); },
       "episodes[1].options.action_mode"},
      {"aero_scale of 5",
       [](auto* o) {
         for (int i = 0; i < 5; ++i) o->add_aero_scale(1);
       },
       "episodes[1].options.aero_scale: 5 factors given, expected 0 or 9"},
      {"aero_scale of 10",
       [](auto* o) {
         for (int i = 0; i < 10; ++i) o->add_aero_scale(1);
       },
       "episodes[1].options.aero_scale"},
      {"aero_scale NaN",
       [](auto* o) {
         for (int i = 0; i < 9; ++i) o->add_aero_scale(i == 4 ? kNaN : 1.0);
       },
       "episodes[1].options.aero_scale[4] (d_n): must be finite"},
      {"aero_scale negative",
       [](auto* o) {
         for (int i = 0; i < 9; ++i) o->add_aero_scale(i == 6 ? -0.5 : 1.0);
       },
       "episodes[1].options.aero_scale[6] (b_m)"},
  };
  for (const auto& c : option_cases) {
    SCOPED_TRACE(c.name);
    v1::ResetRequest req;
    req.add_episodes();  // a good new episode first: must not be created
    v1::EpisodeOptions* o = req.add_episodes()->mutable_options();
    c.edit(o);
    ExpectStatus(ResetStatus(t_.stub(), InForm(req, GetParam())), C::INVALID_ARGUMENT,
                 columnar() ? ColumnPath(c.field) : c.field);
    ExpectUntouched(c.name);
  }

  struct IdCase {
    const char* name;
    std::function<v1::ResetRequest()> make;
    grpc::StatusCode code;
    const char* field;
  };
  const auto reset_ids = [](std::vector<uint64_t> ids) {
    v1::ResetRequest r;
    for (uint64_t id : ids) r.add_episodes()->set_episode_id(id);
    return r;
  };
  const std::vector<IdCase> id_cases = {
      {"unknown id", [&] { return reset_ids({0, 424242}); }, C::NOT_FOUND,
       "episodes[1].episode_id: episode 424242 not found"},
      {"duplicate id", [&] { return reset_ids({gains_, 0, gains_}); }, C::INVALID_ARGUMENT,
       "episodes[2].episode_id"},
      {"empty batch", [&] { return v1::ResetRequest{}; }, C::INVALID_ARGUMENT, "episodes: empty"},
      {"batch over the limit", [&] { return NewEpisodes(9); }, C::RESOURCE_EXHAUSTED,
       "episodes: 9 items exceed the batch limit of 8"},
      {"server limit", [&] { return NewEpisodes(8, {}); }, C::RESOURCE_EXHAUSTED,
       "episodes: creating 8 episodes would exceed the server limit of 10"},
  };
  for (const auto& c : id_cases) {
    SCOPED_TRACE(c.name);
    ExpectStatus(ResetStatus(t_.stub(), InForm(c.make(), GetParam())), c.code,
                 columnar() ? ColumnPath(c.field) : c.field);
    ExpectUntouched(c.name);
  }
}

// The batch-level messages word for word, as docs/bad-input.md gives them:
// a repeated id (Step, Reset) and a Close over the batch limit.
TEST_F(EnvBadInput, BatchMessagesInFull) {
  const std::string g = std::to_string(gains_);
  const grpc::Status step = StepStatus(t_.stub(), StepAll({gains_, bystander_, gains_}));
  EXPECT_EQ(step.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(step.error_message(),
            "steps[2].episode_id: episode " + g +
                " appears more than once in the batch (also steps[0]); each episode at most "
                "once per request");
  ExpectUntouched("step duplicate");

  v1::ResetRequest reset;
  for (uint64_t id : {gains_, uint64_t{0}, gains_}) reset.add_episodes()->set_episode_id(id);
  const grpc::Status again = ResetStatus(t_.stub(), reset);
  EXPECT_EQ(again.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(again.error_message(),
            "episodes[2].episode_id: episode " + g +
                " appears more than once in the batch (also episodes[0]); each episode at most "
                "once per request");
  ExpectUntouched("reset duplicate");

  v1::CloseRequest close;
  for (int i = 0; i < 9; ++i) close.add_episode_ids(gains_);
  grpc::ClientContext ctx;
  v1::CloseResponse closed;
  const grpc::Status over = t_.stub().Close(&ctx, close, &closed);
  EXPECT_EQ(over.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(over.error_message(), "episode_ids: 9 items exceed the batch limit of 8");
  ExpectUntouched("close over the limit");
}

TEST_P(EnvBadInputForms, SessionErrorsAreInBand) {
  SessionClient s(t_.stub());
  const auto mine = s.ResetIds(InForm(NewEpisodes(2, Options(5)), GetParam()));
  ASSERT_EQ(mine.size(), 2u);
  struct Case {
    const char* name;
    v1::SessionRequest request;  // its step or reset is packed by ToColumns in the columnar runs
    grpc::StatusCode code;
    const char* field;
    const char* column_field;
  };
  std::vector<Case> cases;
  {
    v1::SessionRequest r;
    *r.mutable_step() = StepAll(mine, {1, 2});
    cases.push_back({"short action", r, grpc::StatusCode::INVALID_ARGUMENT, "steps[0].action",
                     "columns.action_dim: 2 is not an action size"});
  }
  {
    v1::SessionRequest r;
    *r.mutable_step() = StepAll({mine[0], gains_});  // a unary episode
    cases.push_back({"foreign id", r, grpc::StatusCode::NOT_FOUND, "steps[1].episode_id",
                     "columns.episode_ids[1]: episode"});
  }
  {
    v1::SessionRequest r;
    *r.mutable_reset() = NewEpisodes(5);  // 2 + 5 > 6 per session
    cases.push_back({"per-session limit", r, grpc::StatusCode::RESOURCE_EXHAUSTED,
                     "episodes: creating 5 episodes would exceed the per-session limit of 6",
                     "columns.episode_ids: creating 5 episodes would exceed the per-session "
                     "limit of 6"});
  }
  {
    v1::SessionRequest r;
    r.mutable_reset()->add_episodes()->mutable_options()->set_substeps(0);
    cases.push_back({"bad option", r, grpc::StatusCode::INVALID_ARGUMENT,
                     "episodes[0].options.substeps", "columns.per_episode_options[0].substeps"});
  }
  {
    v1::SessionRequest r;
    r.mutable_reset()->add_episodes();
    r.mutable_reset()->add_episodes()->mutable_options()->set_alpha_limit_deg(0);
    cases.push_back({"bad divergence option", r, grpc::StatusCode::INVALID_ARGUMENT,
                     "episodes[1].options.alpha_limit_deg: 0 is outside [1, 180]",
                     "columns.per_episode_options[1].alpha_limit_deg: 0 is outside [1, 180]"});
  }
  {
    v1::SessionRequest r;
    cases.push_back({"no kind", r, grpc::StatusCode::INVALID_ARGUMENT, "kind: not set",
                     "kind: not set"});
  }
  {
    v1::SessionRequest r;
    r.mutable_step();
    cases.push_back({"empty step", r, grpc::StatusCode::INVALID_ARGUMENT, "steps: empty",
                     "columns.episode_ids: empty batch"});
  }
  for (auto& c : cases) {
    SCOPED_TRACE(c.name);
    if (columnar() && c.request.has_step()) *c.request.mutable_step() = ToColumns(c.request.step());
    if (columnar() && c.request.has_reset()) {
      *c.request.mutable_reset() = ToColumns(c.request.reset());
    }
    const std::string field = columnar() ? c.column_field : c.field;
    const auto resp = s.Call(c.request);
    ASSERT_TRUE(resp.has_error());
    EXPECT_EQ(resp.error().code(), static_cast<int>(c.code)) << resp.error().message();
    EXPECT_NE(resp.error().message().find(field), std::string::npos) << resp.error().message();
    // The stream lives on and its episodes were not stepped.
    const auto ok = s.Call([&] {
      v1::SessionRequest r;
      r.mutable_spec();
      return r;
    }());
    EXPECT_TRUE(ok.has_spec());
  }
  const auto st = s.Step(InForm(StepAll(mine), GetParam()));
  ASSERT_TRUE(st.has_step());
  const auto rows = Rows(st.step(), columnar());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].state().step(), 1u);
  EXPECT_TRUE(s.End().ok());
  ExpectUntouched("after the session");
}

// What only the columnar form can get wrong at reset: the packing of its
// arrays, the per-episode options' count and one action mode per batch.
TEST_F(EnvBadInput, ResetColumnShapes) {
  using C = grpc::StatusCode;
  const auto columns = [](std::vector<uint64_t> ids) {
    v1::ResetRequest r;
    r.mutable_columns()->set_episode_ids(Packed(ids));
    return r;
  };
  v1::EpisodeOptions fin;
  fin.set_action_mode(v1::ACTION_MODE_FIN);
  struct Case {
    const char* name;
    v1::ResetRequest request;
    grpc::StatusCode code;
    std::string message;  // the whole message
  };
  std::vector<Case> cases;
  {
    v1::ResetRequest r = columns({0, 0});
    r.mutable_columns()->mutable_episode_ids()->push_back('x');
    cases.push_back({"ids not whole uint64s", r, C::INVALID_ARGUMENT,
                     "columns.episode_ids: 17 bytes is not a whole number of uint64 (8 bytes "
                     "each)"});
  }
  {
    v1::ResetRequest r = columns({0, 0, 0});
    *r.mutable_columns()->add_per_episode_options() = Options(1);
    *r.mutable_columns()->add_per_episode_options() = Options(2);
    cases.push_back({"per-episode options for 2 of 3 rows", r, C::INVALID_ARGUMENT,
                     "columns.per_episode_options: 2 entries for 3 rows (send none and "
                     "`options` for every row, or one per row)"});
  }
  {
    v1::ResetRequest r = columns({0, gains_});
    r.mutable_columns()->set_seeds(Packed(std::vector<uint64_t>{7}));
    cases.push_back({"one seed for 2 rows", r, C::INVALID_ARGUMENT,
                     "columns.seeds: 8 bytes is not 2 rows of uint64"});
  }
  {
    v1::ResetRequest r = columns({0, 0, 0});
    *r.mutable_columns()->add_per_episode_options() = Options(1);
    *r.mutable_columns()->add_per_episode_options() = Options(2);
    *r.mutable_columns()->add_per_episode_options() = fin;
    cases.push_back({"mixed action modes", r, C::INVALID_ARGUMENT,
                     "columns.per_episode_options[2].action_mode: fin, but row 0 is gains (the "
                     "rows of a columnar batch share one observation size; reset each mode in "
                     "its own batch)"});
  }
  {
    v1::ResetRequest r = columns({0, 0});
    r.mutable_columns()->mutable_options()->set_substeps(0);
    cases.push_back({"bad shared option", r, C::INVALID_ARGUMENT,
                     "columns.options.substeps: 0 is outside [1, 1000]"});
  }
  {
    v1::ResetRequest r = columns({0});
    r.add_episodes();
    cases.push_back({"both forms", r, C::INVALID_ARGUMENT,
                     "episodes, columns: both set (a request is either per-episode items or "
                     "columns)"});
  }
  {
    v1::ResetRequest r = columns({gains_, 0, gains_});
    cases.push_back({"duplicate, whole message", r, C::INVALID_ARGUMENT,
                     "columns.episode_ids[2]: episode " + std::to_string(gains_) +
                         " appears more than once in the batch (also columns.episode_ids[0]); "
                         "each episode at most once per request"});
  }
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const grpc::Status s = ResetStatus(t_.stub(), c.request);
    EXPECT_EQ(s.error_code(), c.code) << s.error_message();
    EXPECT_EQ(s.error_message(), c.message);
    ExpectUntouched(c.name);
  }
}

TEST_F(EnvBadInput, OversizedMessageIsRefusedByGrpc) {
  EnvServerConfig config = TestConfig();
  config.limits.max_message_bytes = 64 << 10;
  TestServer small(config);
  const auto ids = ResetOk(small.stub(), NewEpisodes(1));
  v1::StepRequest huge = StepAll(ids);
  for (int i = 0; i < 20000; ++i) huge.mutable_steps(0)->add_action(1.0);
  const grpc::Status s = StepStatus(small.stub(), huge);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  EXPECT_TRUE(small.Serving());
  EXPECT_EQ(StepOk(small.stub(), StepAll(ids)).results(0).state().step(), 1u);
}

TEST_F(EnvBadInput, UnparsableBytesAreRefused) {
  grpc::GenericStub generic(t_.channel());
  const std::string garbage = "\xff\xff\xff\xff\x0f not a protobuf";
  for (const std::string method : {"Step", "Reset", "Close", "GetSpec", "Stats"}) {
    SCOPED_TRACE(method);
    const std::string path = "/aeropilot.v1.EnvService/" + method;
    grpc::Slice slice(garbage);
    grpc::ByteBuffer request(&slice, 1);
    grpc::ByteBuffer response;
    grpc::ClientContext ctx;
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    grpc::Status status;
    generic.UnaryCall(&ctx, path, grpc::StubOptions(), &request, &response,
                      [&](grpc::Status s) {
                        std::lock_guard<std::mutex> lock(mu);
                        status = s;
                        done = true;
                        cv.notify_all();
                      });
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done; });
    // gRPC's callback API rejects the bytes before the service runs (with
    // UNIMPLEMENTED); the server's interceptor turns that into this.
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_EQ(status.error_message(),
              "request: missing, or its bytes do not parse as the request message of " + path);
    lock.unlock();
    ExpectUntouched("garbage bytes");
  }
}

// On a Session stream gRPC cannot tell the reactor why a read failed: bytes
// that do not parse end the stream like a half-close (no answer, status OK),
// and the stream's episodes are freed.
TEST_F(EnvBadInput, UnparsableBytesOnASessionStreamEndIt) {
  grpc::GenericStub generic(t_.channel());
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  void* tag = nullptr;
  bool ok = false;
  const auto next = [&](intptr_t want) {
    return cq.Next(&tag, &ok) && tag == reinterpret_cast<void*>(want);
  };
  auto call = generic.PrepareCall(&ctx, "/aeropilot.v1.EnvService/Session", &cq);
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(next(1) && ok);
  v1::SessionRequest reset;
  reset.set_request_id(1);
  *reset.mutable_reset() = NewEpisodes(2);
  grpc::ByteBuffer good;
  bool own = false;
  ASSERT_TRUE(grpc::SerializationTraits<v1::SessionRequest>::Serialize(reset, &good, &own).ok());
  call->Write(good, reinterpret_cast<void*>(2));
  ASSERT_TRUE(next(2) && ok);
  grpc::ByteBuffer answer;
  call->Read(&answer, reinterpret_cast<void*>(3));
  ASSERT_TRUE(next(3) && ok);
  EXPECT_EQ(t_.Stats().live_episodes(), 6u);  // 4 unary + 2 of this stream
  const std::string garbage = "\xff\xff\xff\xff\x0f not a protobuf";
  grpc::Slice slice(garbage);
  grpc::ByteBuffer bad(&slice, 1);
  call->Write(bad, reinterpret_cast<void*>(4));
  ASSERT_TRUE(next(4));
  call->Read(&answer, reinterpret_cast<void*>(5));
  ASSERT_TRUE(next(5));
  EXPECT_FALSE(ok);  // no answer to the bad message
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(6));
  ASSERT_TRUE(next(6));
  EXPECT_TRUE(status.ok()) << status.error_code() << " " << status.error_message();
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  EXPECT_TRUE(Eventually([&] { return t_.Stats().live_episodes() == 4u; }));
  ExpectUntouched("garbage on a stream");
}

TEST(EnvExpiry, IdleUnaryEpisodesExpireAndAnswerNotFound) {
  EnvServerConfig config = TestConfig();
  config.limits.idle_expiry_s = 0.3;
  config.reaper_interval_s = 0.02;
  TestServer t(config);
  const auto idle = ResetOk(t.stub(), NewEpisodes(3, Options(1)));
  const auto busy = ResetOk(t.stub(), NewEpisodes(1, Options(2)));
  SessionClient s(t.stub());
  const auto streamed = s.ResetIds(NewEpisodes(2));
  // Keep one episode in use for 0.6 s: stepping renews its lease.
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(600)) {
    StepOk(t.stub(), StepAll(busy));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(Eventually([&] { return t.Stats().episodes_expired() == 3; }));
  const grpc::Status gone = StepStatus(t.stub(), StepAll({idle[1]}));
  EXPECT_EQ(gone.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(gone.error_message().find("steps[0].episode_id"), std::string::npos);
  EXPECT_NE(gone.error_message().find("expired"), std::string::npos) << gone.error_message();
  v1::ResetRequest re;
  re.add_episodes()->set_episode_id(idle[0]);
  EXPECT_EQ(ResetStatus(t.stub(), re).error_code(), grpc::StatusCode::NOT_FOUND);
  // The busy one and the stream's (no lease: they live as long as the stream) survive.
  EXPECT_EQ(StepOk(t.stub(), StepAll(busy)).results(0).state().step() > 0, true);
  const auto r = s.Step(StepAll(streamed));
  ASSERT_TRUE(r.has_step()) << r.error().message();
  EXPECT_EQ(t.Stats().live_episodes(), 3u);
  EXPECT_TRUE(s.End().ok());
}

}  // namespace
}  // namespace aeropilot::env::testing
