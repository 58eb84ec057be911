// Reproduces every trajectory in tests/data/reference/ (independent numpy
// implementation) within the tolerances cases.json states.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace aeropilot::sim {
namespace {

using nlohmann::json;

const std::string kDir = AEROPILOT_REFERENCE_DIR;

json LoadCases() {
  std::ifstream in(kDir + "/cases.json");
  EXPECT_TRUE(in) << "cannot open " << kDir << "/cases.json";
  return json::parse(in);
}

// Rows of the CSV as name -> value (the reward of row 0 is empty: NaN).
std::vector<std::map<std::string, double>> LoadCsv(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) names.push_back(c);
  }
  std::vector<std::map<std::string, double>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::map<std::string, double> row;
    size_t i = 0;
    for (std::string c; i < names.size(); ++i) {
      if (!std::getline(ss, c, ',')) c.clear();
      row[names[i]] = c.empty() ? NAN : std::stod(c);
    }
    rows.push_back(row);
  }
  return rows;
}

class ReferenceTrajectoryTest : public ::testing::TestWithParam<int> {};

TEST_P(ReferenceTrajectoryTest, ReproducesTrajectoryAndReturn) {
  const json cases = LoadCases();
  ASSERT_LT(GetParam(), static_cast<int>(cases["cases"].size()));
  const json& c = cases["cases"][GetParam()];
  SCOPED_TRACE(c["id"].get<std::string>());
  const auto rows = LoadCsv(kDir + "/" + c["file"].get<std::string>());
  ASSERT_EQ(rows.size(), 201u);

  EpisodeRequest req;
  req.seed = 0;
  req.alpha0_deg = c["alpha0_deg"].get<double>();
  req.mach0 = c["mach0"].get<double>();
  req.h0_m = c["h0_m"].get<double>();
  req.command_mps2 = c["command_mps2"].get<double>();
  req.reward = c["reward"] == "shaped" ? RewardVariant::kShaped : RewardVariant::kUnshaped;
  req.substeps = c["substeps"].get<int>();
  AeroScale scale;
  for (int i = 0; i < kAeroCoefficientCount; ++i) scale[i] = c["aero_scale"][i].get<double>();
  req.aero_scale = scale;
  ASSERT_TRUE(ValidateEpisodeRequest(req).ok()) << ValidateEpisodeRequest(req);

  Episode ep;
  ep.Reset(ResolveEpisodeConfig(req, 0));
  const double tol_az = c["tolerance"]["az_mps2"].get<double>();
  const double tol_alpha = c["tolerance"]["alpha_rad"].get<double>();

  auto check_row = [&](int k) {
    const EpisodeSnapshot s = ep.Snapshot();
    const auto& r = rows[k];
    ASSERT_EQ(r.at("step"), k);
    EXPECT_NEAR(s.t, r.at("t"), 1e-12) << "k=" << k;
    EXPECT_NEAR(s.alpha, r.at("alpha"), tol_alpha) << "k=" << k;
    EXPECT_NEAR(s.theta, r.at("theta"), tol_alpha) << "k=" << k;
    EXPECT_NEAR(s.az, r.at("az"), tol_az) << "k=" << k;
    EXPECT_NEAR(s.az_ref, r.at("az_ref"), 1e-9 * std::max(1.0, std::fabs(r.at("az_ref"))))
        << "k=" << k;
    EXPECT_NEAR(s.mach, r.at("mach"), 1e-6) << "k=" << k;
    EXPECT_NEAR(s.h, r.at("h"), 1e-3) << "k=" << k;
    EXPECT_NEAR(s.q, r.at("q"), 100 * tol_alpha) << "k=" << k;
    EXPECT_NEAR(s.delta, r.at("delta"), tol_alpha) << "k=" << k;
    EXPECT_NEAR(s.delta_dot, r.at("delta_dot"), 100 * tol_alpha) << "k=" << k;
  };
  check_row(0);

  double ret = 0.0;
  for (int k = 0; k < 200; ++k) {
    const json& g = c["gains_mode"] == "constant" ? c["gains"] : c["gains"][k];
    const double action[4] = {g[0].get<double>(), g[1].get<double>(), g[2].get<double>(),
                              g[3].get<double>()};
    ASSERT_FALSE(ep.done());
    const StepOutcome out = ep.Step(action);
    ret += out.reward;
    check_row(k + 1);
    EXPECT_NEAR(out.reward, rows[k + 1].at("reward"),
                2e-4 * std::max(1.0, std::fabs(rows[k + 1].at("reward"))))
        << "k=" << k + 1;
    EXPECT_FALSE(out.terminated);
    EXPECT_EQ(out.truncated, k == 199);
  }
  EXPECT_TRUE(ep.done());
  const double ref_return = c["return"].get<double>();
  const double tol = std::max(c["tolerance"]["return_abs"].get<double>(),
                              c["tolerance"]["return_rel"].get<double>() * std::fabs(ref_return));
  EXPECT_NEAR(ret, ref_return, tol);
}

INSTANTIATE_TEST_SUITE_P(PublicCases, ReferenceTrajectoryTest, ::testing::Range(0, 6));

TEST(ReferenceCasesTest, SetHasSixCases) { EXPECT_EQ(LoadCases()["cases"].size(), 6u); }

}  // namespace
}  // namespace aeropilot::sim
