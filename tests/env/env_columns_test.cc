// The columnar form of Reset and Step (env.proto, "Columnar batches") against
// the per-episode form: the same episodes stepped both ways give the same
// observations, rewards, flags and states bit for bit, over the unary RPCs
// and a Session stream, through truncation and divergence; the reply comes
// in the request's form; shared options, the seeds column and with_state do
// what the contract says.
#include <algorithm>

#include <google/protobuf/util/message_differencer.h>

#include "tests/env/env_test_util.h"

namespace aeropilot::env::testing {
namespace {

using google::protobuf::util::MessageDifferencer;

enum class Transport { kUnary, kSession };

// Reset / Step over the unary RPCs or one Session stream.
class Via {
 public:
  Via(TestServer& t, Transport transport) : t_(t) {
    if (transport == Transport::kSession) session_ = std::make_unique<SessionClient>(t.stub());
  }
  ~Via() {
    if (session_) EXPECT_TRUE(session_->End().ok());
  }
  v1::ResetResponse Reset(const v1::ResetRequest& r) {
    if (!session_) {
      v1::ResetResponse out;
      ResetOk(t_.stub(), r, &out);
      return out;
    }
    const v1::SessionResponse s = session_->Reset(r);
    EXPECT_TRUE(s.has_reset()) << s.error().message();
    return s.reset();
  }
  v1::StepResponse Step(const v1::StepRequest& r) {
    if (!session_) return StepOk(t_.stub(), r);
    const v1::SessionResponse s = session_->Step(r);
    EXPECT_TRUE(s.has_step()) << s.error().message();
    return s.step();
  }

 private:
  TestServer& t_;
  std::unique_ptr<SessionClient> session_;
};

class EnvColumns : public ::testing::TestWithParam<Transport> {
 protected:
  TestServer t_;
};

INSTANTIATE_TEST_SUITE_P(Transports, EnvColumns,
                         ::testing::Values(Transport::kUnary, Transport::kSession),
                         [](const auto& info) {
                           return info.param == Transport::kUnary ? "Unary" : "Session";
                         });

// Row j's action at step k: stabilising gains that vary by row and step,
// and for row 3 gains that diverge within a few steps.
std::vector<double> GainsFor(int j, int k) {
  if (j == 3) return {3, 0.05, 100, 2};
  return {1.2 + 0.05 * j, 0.01 - 0.0005 * k / 50.0, 5.0 + j, -0.25};
}

// Every row of a reset or step compared bit for bit (ids aside: the two
// batches are different episodes), plus seed and options at reset.
void ExpectSameRows(const std::vector<v1::EpisodeResult>& items,
                    const std::vector<v1::EpisodeResult>& columns, bool reset) {
  ASSERT_EQ(items.size(), columns.size());
  for (size_t j = 0; j < items.size(); ++j) {
    SCOPED_TRACE("row " + std::to_string(j));
    ExpectSameResult(items[j], columns[j]);
    if (reset) {
      EXPECT_EQ(items[j].seed(), columns[j].seed());
      EXPECT_TRUE(MessageDifferencer::Equals(items[j].options(), columns[j].options()))
          << items[j].options().DebugString() << " vs " << columns[j].options().DebugString();
    }
  }
}

TEST_P(EnvColumns, SameEpisodesSteppedBothWaysAreBitIdentical) {
  Via via(t_, GetParam());
  v1::ResetRequest items;
  for (int j = 0; j < 5; ++j) {
    v1::EpisodeOptions* o = items.add_episodes()->mutable_options();
    *o = Options(100 + j);
    if (j == 1) o->set_max_steps(37);        // truncated early
    if (j == 2) o->set_substeps(3);
    if (j == 3) o->set_alpha_limit_deg(60);  // diverges (GainsFor)
    if (j == 4) o->set_reward(v1::REWARD_VARIANT_UNSHAPED);
  }
  const v1::ResetResponse a = via.Reset(items);
  const v1::ResetResponse b = via.Reset(ToColumns(items));
  ExpectSameRows(Rows(a, false), Rows(b, true), /*reset=*/true);
  const std::vector<uint64_t> ids_a = Ids(a), ids_b = Ids(b);
  ASSERT_EQ(ids_b.size(), 5u);
  for (uint64_t id : ids_b) EXPECT_EQ(std::find(ids_a.begin(), ids_a.end(), id), ids_a.end());

  std::vector<bool> live(5, true);
  bool terminated = false, truncated = false;
  for (int k = 0; std::count(live.begin(), live.end(), true) > 0; ++k) {
    SCOPED_TRACE("step " + std::to_string(k));
    ASSERT_LT(k, 300);
    v1::StepRequest step_a, step_b;
    std::vector<int> rows;
    for (int j = 0; j < 5; ++j) {
      if (!live[j]) continue;
      rows.push_back(j);
      *step_a.add_steps() = StepAll({ids_a[j]}, GainsFor(j, k)).steps(0);
      *step_b.add_steps() = StepAll({ids_b[j]}, GainsFor(j, k)).steps(0);
    }
    const auto ra = Rows(via.Step(step_a), false);
    const auto rb = Rows(via.Step(ToColumns(step_b)), true);
    ExpectSameRows(ra, rb, false);
    ASSERT_EQ(ra.size(), rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(rb[i].episode_id(), ids_b[rows[i]]);  // request order
      terminated |= ra[i].terminated();
      truncated |= ra[i].truncated();
      if (ra[i].terminated() || ra[i].truncated()) live[rows[i]] = false;
    }
  }
  EXPECT_TRUE(terminated);
  EXPECT_TRUE(truncated);
}

TEST_P(EnvColumns, FinModeBatchesAreBitIdentical) {
  Via via(t_, GetParam());
  v1::EpisodeOptions fin = Options(0);
  fin.set_action_mode(v1::ACTION_MODE_FIN);
  v1::ResetRequest items;
  for (int j = 0; j < 3; ++j) {
    *items.add_episodes()->mutable_options() = fin;
    items.mutable_episodes(j)->mutable_options()->set_seed(7 + j);
  }
  const v1::ResetResponse a = via.Reset(items);
  const v1::ResetResponse b = via.Reset(ToColumns(items));
  EXPECT_EQ(b.columns().observation_dim(), 6u);
  ExpectSameRows(Rows(a, false), Rows(b, true), true);
  for (int k = 0; k < 50; ++k) {
    v1::StepRequest step_a, step_b;
    for (int j = 0; j < 3; ++j) {
      *step_a.add_steps() = StepAll({Ids(a)[j]}, {-0.05 + 0.002 * k + 0.01 * j}).steps(0);
      *step_b.add_steps() = StepAll({Ids(b)[j]}, {-0.05 + 0.002 * k + 0.01 * j}).steps(0);
    }
    const v1::StepResponse rb = via.Step(ToColumns(step_b));
    EXPECT_EQ(rb.columns().observation_dim(), 6u);
    ExpectSameRows(Rows(via.Step(step_a), false), Rows(rb, true), false);
  }
}

// Shared options plus the seeds column reset the same episodes as one item
// per row with that seed; re-initialising by id works in columns too.
TEST_P(EnvColumns, SharedOptionsAndSeedsColumn) {
  Via via(t_, GetParam());
  v1::EpisodeOptions shared = Options(999);  // overridden by the seeds column
  shared.set_mach0(3.3);
  shared.set_max_steps(20);
  const std::vector<uint64_t> seeds = {11, 12, 13, 14};
  v1::ResetRequest items;
  for (uint64_t seed : seeds) {
    *items.add_episodes()->mutable_options() = shared;
    items.mutable_episodes()->rbegin()->mutable_options()->set_seed(seed);
  }
  v1::ResetRequest columns;
  columns.mutable_columns()->set_episode_ids(Packed(std::vector<uint64_t>(4, 0)));
  *columns.mutable_columns()->mutable_options() = shared;
  columns.mutable_columns()->set_seeds(Packed(seeds));
  columns.mutable_columns()->set_with_state(true);
  const v1::ResetResponse a = via.Reset(items);
  const v1::ResetResponse b = via.Reset(columns);
  ExpectSameRows(Rows(a, false), Rows(b, true), true);
  for (size_t j = 0; j < seeds.size(); ++j) {
    EXPECT_EQ(Unpacked<uint64_t>(b.columns().seeds(), j), seeds[j]);
    EXPECT_EQ(b.columns().options(static_cast<int>(j)).seed(), seeds[j]);
  }

  // Step both 5 times, then re-initialise the columnar ones by id with shared
  // options and no seeds: every row takes the shared seed.
  for (int k = 0; k < 5; ++k) {
    via.Step(StepAll(Ids(a)));
    via.Step(ToColumns(StepAll(Ids(b))));
  }
  v1::ResetRequest again;
  again.mutable_columns()->set_episode_ids(Packed(Ids(b)));
  *again.mutable_columns()->mutable_options() = shared;
  again.mutable_columns()->set_with_state(true);
  const v1::ResetResponse c = via.Reset(again);
  EXPECT_EQ(Ids(c), Ids(b));  // the same episodes, re-initialised
  v1::ResetRequest want;
  for (int j = 0; j < 4; ++j) *want.add_episodes()->mutable_options() = shared;
  const auto rows = Rows(c, true);
  ExpectSameRows(Rows(via.Reset(want), false), rows, true);
  for (const auto& r : rows) EXPECT_EQ(r.seed(), 999u);
}

// Without with_state the reply has no states, and is otherwise the same.
TEST_P(EnvColumns, StatesOnlyWhenAskedFor) {
  Via via(t_, GetParam());
  const auto ids = Ids(via.Reset(ToColumns(NewEpisodes(3, Options(5)), /*with_state=*/false)));
  ASSERT_EQ(ids.size(), 3u);
  const v1::StepResponse without = via.Step(ToColumns(StepAll(ids), /*with_state=*/false));
  EXPECT_EQ(without.columns().state_dim(), 0u);
  EXPECT_TRUE(without.columns().states().empty());
  EXPECT_EQ(without.columns().rows(), 3u);
  EXPECT_EQ(without.columns().observations().size(), 3u * 3 * sizeof(double));
  EXPECT_EQ(without.columns().terminated().size(), 3u);
  EXPECT_TRUE(without.columns().seeds().empty());  // reset only
  EXPECT_EQ(without.columns().options_size(), 0);

  const auto twin = Ids(via.Reset(NewEpisodes(3, Options(5))));
  via.Step(StepAll(twin));
  const v1::StepResponse with = via.Step(ToColumns(StepAll(ids)));
  const auto items = Rows(via.Step(StepAll(twin)), false);
  EXPECT_EQ(with.columns().state_dim(), 13u);
  EXPECT_EQ(with.columns().states().size(), 3u * 13 * sizeof(double));
  ExpectSameRows(items, Rows(with, true), false);
  EXPECT_EQ(items[0].state().step(), 2u);
}

// A batch past inline_batch is stepped over the thread pool: rows written
// from several threads land in their own places.
TEST_P(EnvColumns, BatchesOverThePoolKeepRowOrder) {
  Via via(t_, GetParam());
  constexpr int kRows = 300;
  v1::ResetRequest items;
  for (int j = 0; j < kRows; ++j) *items.add_episodes()->mutable_options() = Options(1000 + j);
  const v1::ResetResponse a = via.Reset(items);
  const v1::ResetResponse b = via.Reset(ToColumns(items));
  ExpectSameRows(Rows(a, false), Rows(b, true), true);
  for (int k = 0; k < 3; ++k) {
    v1::StepRequest step_a, step_b;
    for (int j = 0; j < kRows; ++j) {
      *step_a.add_steps() = StepAll({Ids(a)[j]}, GainsFor(j % 3, k)).steps(0);
      *step_b.add_steps() = StepAll({Ids(b)[j]}, GainsFor(j % 3, k)).steps(0);
    }
    ExpectSameRows(Rows(via.Step(step_a), false), Rows(via.Step(ToColumns(step_b)), true), false);
  }
}

}  // namespace
}  // namespace aeropilot::env::testing
