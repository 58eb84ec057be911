#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "server/eval/baseline_design.h"
#include "server/eval/gain_table.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

const std::string kCommitted =
    std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv";

TEST(BaselineTable, RegenerationEqualsTheCommittedFile) {
  const auto committed = ReadGainTableCsv(kCommitted).value();
  const auto fresh = DesignBaselineTable(BaselineDesignSpec{}, 2);
  ASSERT_EQ(committed.size(), fresh.size());
  // The file holds 9 significant digits; allow for rounding and for
  // floating-point differences between builds (-march).
  auto near = [](double a, double b, double rel) {
    return std::abs(a - b) <= rel * std::max(1.0, std::max(std::abs(a), std::abs(b)));
  };
  for (size_t i = 0; i < fresh.size(); ++i) {
    const auto& c = committed[i];
    const auto& f = fresh[i];
    SCOPED_TRACE("row " + std::to_string(i) + " alpha " + std::to_string(c.abs_alpha_deg) +
                 " M " + std::to_string(c.mach) + " h " + std::to_string(c.h_m));
    EXPECT_EQ(c.abs_alpha_deg, f.abs_alpha_deg);
    EXPECT_EQ(c.mach, f.mach);
    EXPECT_EQ(c.h_m, f.h_m);
    const auto cg = c.gains.ToArray(), fg = f.gains.ToArray();
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(near(cg[j], fg[j], 1e-4)) << j << ": " << cg[j] << " vs " << fg[j];
    EXPECT_NEAR(c.omega_n_rad_s, f.omega_n_rad_s, 0.02);
    EXPECT_EQ(c.meets_margins, f.meets_margins);
  }
}

TEST(BaselineTable, MostOfTheGridMeetsTheMargins) {
  const auto rows = ReadGainTableCsv(kCommitted).value();
  int meets = 0;
  for (const auto& r : rows) {
    meets += r.meets_margins;
    EXPECT_GT(r.gains.k_dc, 0);
    EXPECT_GT(r.gains.k_a, 0);
    EXPECT_GT(r.gains.k_i, 0);
    EXPECT_LT(r.gains.k_g, 0);
  }
  EXPECT_GT(meets, static_cast<int>(0.9 * rows.size()));
}

GainTable TwoByTwo() {
  std::vector<sim::Gains> g;
  for (int a = 0; a < 2; ++a)
    for (int m = 0; m < 2; ++m)
      for (int h = 0; h < 2; ++h) g.push_back({1.0 + a, 0.01 * (1 + m), 10.0 * (1 + h), -0.5});
  return GainTable::Make({0, 10}, {2, 4}, {6000, 10000}, g).value();
}

TEST(GainTable, InterpolatesTrilinearlyAndClampsOutside) {
  const GainTable t = TwoByTwo();
  const sim::Gains corner = t.At(10 * sim::kDegToRad, 4, 10000);
  EXPECT_DOUBLE_EQ(corner.k_dc, 2.0);
  EXPECT_DOUBLE_EQ(corner.k_a, 0.02);
  EXPECT_DOUBLE_EQ(corner.k_i, 20.0);
  const sim::Gains mid = t.At(-5 * sim::kDegToRad, 3, 8000);  // |alpha| is scheduled
  EXPECT_NEAR(mid.k_dc, 1.5, 1e-12);
  EXPECT_NEAR(mid.k_a, 0.015, 1e-12);
  EXPECT_NEAR(mid.k_i, 15.0, 1e-12);
  EXPECT_NEAR(mid.k_g, -0.5, 1e-12);
  const sim::Gains out = t.At(30 * sim::kDegToRad, 1, 20000);
  EXPECT_DOUBLE_EQ(out.k_dc, 2.0);
  EXPECT_DOUBLE_EQ(out.k_a, 0.01);
  EXPECT_DOUBLE_EQ(out.k_i, 20.0);
}

TEST(GainTable, BadInputNamesTheField) {
  auto msg = [](const absl::StatusOr<GainTable>& t) {
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(t.status().message());
  };
  EXPECT_EQ(msg(GainTable::Make({0, 0}, {2}, {6000}, {{}, {}})),
            "abs_alpha_deg: must be strictly increasing");
  EXPECT_EQ(msg(GainTable::Make({0}, {2}, {6000}, {{}, {}})),
            "gains: has 2 entries, the grid needs 1");
  EXPECT_EQ(msg(GainTable::Make({0}, {2}, {6000}, {{1, 0.01, NAN, -1}})),
            "gains[0].k_i: must be finite");
  EXPECT_EQ(msg(GainTable::Make({0}, {}, {6000}, {})), "mach: must not be empty");
}

TEST(GainTable, CsvErrorsNameTheFileAndLine) {
  EXPECT_EQ(ReadGainTableCsv("/nonexistent/table.csv").status().code(), absl::StatusCode::kNotFound);
  const std::string path = std::string(AEROPILOT_BINARY_DIR) + "/gain_table_bad.csv";
  {
    std::ofstream f(path);
    f << "# comment\nheader\n0,2,6000,1,0.01,5,-0.25,10,12,60,1\n0,3,6000,1,0.01,x5,-0.25,10,12,60,1\n";
  }
  const auto bad = ReadGainTableCsv(path);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(), path + ":4: bad number 'x5'");
  {
    std::ofstream f(path);
    f << "header\n0,2,6000\n";
  }
  EXPECT_EQ(ReadGainTableCsv(path).status().message(), path + ":2: expected 11 columns, got 3");
  std::remove(path.c_str());
  EXPECT_EQ(WriteGainTableCsv("/nonexistent/out.csv", {}, {}).code(),
            absl::StatusCode::kPermissionDenied);
}

TEST(GainTable, CsvRoundTrip) {
  std::vector<GainTableRow> rows;
  for (double a : {0.0, 5.0})
    for (double m : {2.0, 3.0})
      for (double h : {6000.0}) {
        GainTableRow r;
        r.abs_alpha_deg = a;
        r.mach = m;
        r.h_m = h;
        r.gains = {1.1 + a, 0.004, 12.5, -0.3 - m};
        r.meets_margins = a == 0;
        rows.push_back(r);
      }
  const std::string path = std::string(AEROPILOT_BINARY_DIR) + "/gain_table_roundtrip.csv";
  ASSERT_TRUE(WriteGainTableCsv(path, rows, {"test"}).ok());
  const auto back = ReadGainTableCsv(path).value();
  ASSERT_EQ(back.size(), rows.size());
  const GainTable t = TableFromRows(back).value();
  EXPECT_DOUBLE_EQ(t.At(5 * sim::kDegToRad, 3.0, 6000).k_g, -3.3);
  EXPECT_EQ(back[1].meets_margins, true);
  EXPECT_EQ(back[2].meets_margins, false);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace aeropilot::eval
