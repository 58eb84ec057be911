// ResultColumnsWriter against FillResult: a row of the columnar reply holds
// the per-episode result's values bit for bit (rows written in any order, as
// the thread pool's chunks do), states and reset fields only when asked for;
// and the packed arrays' shape checks name the field and the shape.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"
#include "server/protocol/packed_array.h"
#include "server/protocol/result_columns.h"
#include "server/sim/options.h"
#include "tests/env/env_test_util.h"

namespace aeropilot::protocol {
namespace {

using env::testing::ColumnRow;
using env::testing::ExpectSameResult;

std::vector<sim::Episode> Episodes(int n, sim::ActionMode mode) {
  std::vector<sim::Episode> episodes(n);
  for (int i = 0; i < n; ++i) {
    sim::EpisodeRequest r;
    r.seed = 40 + i;
    r.action_mode = mode;
    episodes[i].Reset(sim::ResolveEpisodeConfig(r, 0));
  }
  return episodes;
}

TEST(ResultColumns, RowsHoldTheItemFormsValuesBitForBit) {
  for (const sim::ActionMode mode : {sim::ActionMode::kGains, sim::ActionMode::kFin}) {
    SCOPED_TRACE(mode == sim::ActionMode::kFin ? "fin" : "gains");
    constexpr int kRows = 5;
    auto episodes = Episodes(kRows, mode);
    const std::vector<double> action =
        mode == sim::ActionMode::kFin ? std::vector<double>{0.02} : std::vector<double>{1.2, 0.01, 5, -0.25};
    std::vector<sim::StepOutcome> outcomes;
    for (auto& e : episodes) {
      for (int k = 0; k < 3; ++k) e.Step(action);
      outcomes.push_back(e.Step(action));
    }
    const int obs = static_cast<int>(sim::ObservationSpace(mode).size());
    v1::ResultColumns columns;
    columns.set_rows(99);  // cleared by the writer
    ResultColumnsWriter writer(&columns, kRows, obs, /*with_state=*/true, /*reset=*/false);
    for (int i : {3, 0, 4, 1, 2}) writer.Write(i, 1000 + i, episodes[i], outcomes[i]);
    EXPECT_EQ(columns.rows(), static_cast<uint32_t>(kRows));
    EXPECT_EQ(columns.observation_dim(), static_cast<uint32_t>(obs));
    EXPECT_EQ(columns.state_dim(), static_cast<uint32_t>(kStateColumns));
    EXPECT_EQ(columns.observations().size(), kRows * obs * sizeof(double));
    EXPECT_EQ(columns.states().size(), kRows * kStateColumns * sizeof(double));
    EXPECT_TRUE(columns.seeds().empty());
    EXPECT_EQ(columns.options_size(), 0);
    for (int i = 0; i < kRows; ++i) {
      v1::EpisodeResult want;
      FillResult(1000 + i, episodes[i], outcomes[i], &want);
      const v1::EpisodeResult got = ColumnRow(columns, i);
      EXPECT_EQ(got.episode_id(), 1000u + i);
      ExpectSameResult(want, got);
    }
  }
}

TEST(ResultColumns, StatesOnlyWhenAskedForAndResetRowsCarrySeedAndOptions) {
  sim::EpisodeRequest request;
  request.seed = 77;
  request.mach0 = 3.5;
  const sim::EpisodeConfig config = sim::ResolveEpisodeConfig(request, 0);
  sim::Episode episode;
  episode.Reset(config);
  v1::ResultColumns columns;
  ResultColumnsWriter writer(&columns, 1, 3, /*with_state=*/false, /*reset=*/true);
  writer.Write(0, 5, episode, sim::StepOutcome{});
  writer.WriteReset(0, request, config);
  EXPECT_EQ(columns.state_dim(), 0u);
  EXPECT_TRUE(columns.states().empty());
  EXPECT_EQ(env::testing::Unpacked<uint64_t>(columns.seeds(), 0), 77u);
  v1::EpisodeOptions want;
  FillResolvedOptions(request, config, &want);
  ASSERT_EQ(columns.options_size(), 1);
  EXPECT_EQ(columns.options(0).SerializeAsString(), want.SerializeAsString());
  EXPECT_EQ(columns.options(0).mach0(), 3.5);
}

TEST(PackedArray, ShapeErrorsNameTheFieldAndTheShape) {
  EXPECT_TRUE(CheckPackedShape("columns.actions", std::string(96, '\0'), 3, 4, 8, "float64").ok());
  const absl::Status matrix = CheckPackedShape("columns.actions", std::string(24, '\0'), 3, 4, 8, "float64");
  EXPECT_EQ(matrix.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(matrix.message(), "columns.actions: 24 bytes is not 3 rows x 4 columns of float64");
  const absl::Status vector = CheckPackedShape("columns.seeds", std::string(8, '\0'), 2, 1, 8, "uint64");
  EXPECT_EQ(vector.message(), "columns.seeds: 8 bytes is not 2 rows of uint64");
  size_t count = 0;
  EXPECT_TRUE(PackedU64Count("columns.episode_ids", std::string(24, '\0'), &count).ok());
  EXPECT_EQ(count, 3u);
  const absl::Status ragged = PackedU64Count("columns.episode_ids", std::string(20, '\0'), &count);
  EXPECT_EQ(ragged.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ragged.message(), "columns.episode_ids: 20 bytes is not a whole number of uint64 (8 bytes each)");
  // Values are read and written little-endian at any alignment.
  std::string bytes(17, '\0');
  const double v = -1.5;
  StorePacked(bytes.data() + 1, 1, &v);
  EXPECT_EQ(LoadPacked<double>(bytes.substr(1), 1), -1.5);
  const uint64_t id = 0x0102030405060708;
  StorePacked(bytes.data(), 0, &id);
  EXPECT_EQ(static_cast<uint8_t>(bytes[0]), 0x08);  // little-endian
}

}  // namespace
}  // namespace aeropilot::protocol
