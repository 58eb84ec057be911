// The pre-training table: rows become normalised observations and u = the
// map's inverse; malformed files fail naming the field, file and line.
#include "trainer/gain_table.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>

namespace aeropilot::trainer {
namespace {

const std::vector<std::string> kGainsObservation = {"alpha", "mach", "h"};

nn::ActionMap SignAware() {
  return *nn::ActionMap::Create({{"K_DC", 0.3, 3.0, nn::ActionScale::kLog},
                                 {"K_A", 0.0005, 0.05, nn::ActionScale::kLog},
                                 {"K_I", 0.5, 100.0, nn::ActionScale::kLog},
                                 {"K_g", -2.0, -0.02, nn::ActionScale::kLog}});
}

std::string Write(const std::string& text) {
  static int n = 0;
  const auto path = std::filesystem::temp_directory_path() /
                    ("gain_table_test_" + std::to_string(::getpid()) + "_" + std::to_string(n++) + ".csv");
  std::ofstream(path) << text;
  return path.string();
}

std::string ErrorOf(const std::string& text) {
  const auto t = ReadGainTable(Write(text), kGainsObservation, nn::ObservationNormaliser::PaperGains(),
                               SignAware());
  return t.ok() ? "no error" : std::string(t.status().message());
}

TEST(GainTable, RowsBecomeNormalisedObservationsAndMappedTargets) {
  const std::string path = Write(
      "alpha0_deg,mach0,h0_m,K_DC,K_A,K_I,K_g\n"
      "10,3,7000,1.2,0.01,5,-0.25\n"
      "-20,2,14000,3,0.0005,100,-2\n");
  const nn::ActionMap map = SignAware();
  const auto t = ReadGainTable(path, kGainsObservation, nn::ObservationNormaliser::PaperGains(), map);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->obs.cols(), 2);
  EXPECT_NEAR(t->obs(0, 0), 0.5, 1e-6);  // 10 deg / 20 deg
  EXPECT_NEAR(t->obs(1, 0), 0.75, 1e-6);
  EXPECT_NEAR(t->obs(2, 0), 0.5, 1e-6);
  EXPECT_NEAR(t->obs(0, 1), -1.0, 1e-6);
  const double gains[4] = {1.2, 0.01, 5.0, -0.25};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(map.Map(i, t->u(i, 0)), gains[i], 1e-5 * std::abs(gains[i]));
  // Gains at the map's ends stay inside (-1, 1), where atanh and the tanh output can reach.
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(t->u(i, 1)), 0.999f + 1e-6f);
}

TEST(GainTable, MalformedFilesNameTheFieldAndLine) {
  EXPECT_EQ(ErrorOf("alpha0_deg,mach0,h0_m,K_DC,K_A,K_I\n1,2,3,4,5,6\n").rfind(
                "network.pretrain_table: ", 0), 0u);
  EXPECT_NE(ErrorOf("alpha0_deg,mach0,h0_m,K_DC,K_A,K_I\n").find(":1: header"), std::string::npos);
  const std::string header = "alpha0_deg,mach0,h0_m,K_DC,K_A,K_I,K_g\n";
  EXPECT_NE(ErrorOf(header + "1,3,7000,1,0.01,5,-0.2\n1,3,7000,1,0.01,5\n").find(":3: need 7 finite numbers"),
            std::string::npos);
  EXPECT_NE(ErrorOf(header + "1,3,7000,1,0.01,five,-0.2\n").find(":2: need 7"), std::string::npos);
  EXPECT_NE(ErrorOf(header + "1,3,7000,1,0.01,nan,-0.2\n").find(":2: need 7"), std::string::npos);
  EXPECT_NE(ErrorOf(header + "1,3,7000,1,0.01,5,-0.2,\n").find(":2: need 7"), std::string::npos);
  EXPECT_NE(ErrorOf(header).find("no rows"), std::string::npos);
  EXPECT_EQ(ErrorOf(header + "1,3,7000,1,0.01,5,-0.2\n"), "no error");
  const auto missing = ReadGainTable("/nonexistent/table.csv", kGainsObservation,
                                     nn::ObservationNormaliser::PaperGains(), SignAware());
  EXPECT_NE(missing.status().message().find("cannot read '/nonexistent/table.csv'"), std::string::npos);
  // Fin mode's observation is not what the table's starts describe.
  const auto fin = ReadGainTable(Write(header + "1,3,7000,1,0.01,5,-0.2\n"), {"alpha", "q", "mach", "h"},
                                 nn::ObservationNormaliser::Identity(4), SignAware());
  EXPECT_NE(fin.status().message().find("gains mode's observation"), std::string::npos);
}

}  // namespace
}  // namespace aeropilot::trainer
