// Policy checkpoints: round trip, action maps, and clear errors on bad files.
#include <cmath>
#include <filesystem>
#include <numbers>

#include <gtest/gtest.h>

#include "nn/policy.h"

namespace aeropilot::nn {
namespace {

Policy RandomPolicy(ActionMap map, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Mlp actor({3, 64, 64, 4}, OutputActivation::kTanh);
  actor.Initialise(rng);
  for (auto& b : actor.params().biases) b.setRandom();
  return Policy(ObservationNormaliser::PaperGains(), actor, std::move(map), "gains",
                {{"note", "test"}});
}

TEST(ActionMap, PaperMapIsTanhTimesMaxima) {
  const ActionMap m = ActionMap::PaperGains();
  const double max[4] = {3, 0.05, 100, 2};
  for (int i = 0; i < 4; ++i)
    for (double u : {-1.0, -0.3, 0.0, 0.7, 1.0}) EXPECT_NEAR(m.Map(i, u), max[i] * u, 1e-12);
}

TEST(ActionMap, SignAwareAndLogMapsKeepSignsAndInvert) {
  const ActionMap s = ActionMap::SignAwareGains();
  for (double u : {-1.0, 0.0, 1.0}) {
    EXPECT_GE(s.Map(0, u), 0.0);
    EXPECT_LE(s.Map(3, u), 0.0);
  }
  const ActionMap log({{"K_I", 0.5, 100, ActionScale::kLog}, {"K_g", -2, -0.02, ActionScale::kLog}});
  EXPECT_NEAR(log.Map(0, -1), 0.5, 1e-12);
  EXPECT_NEAR(log.Map(0, 1), 100, 1e-9);
  EXPECT_NEAR(log.Map(0, 0), std::sqrt(50.0), 1e-9);  // geometric midpoint
  EXPECT_NEAR(log.Map(1, -1), -2, 1e-12);
  EXPECT_NEAR(log.Map(1, 1), -0.02, 1e-12);
  for (double a : {0.7, 5.0, 42.0}) EXPECT_NEAR(log.Map(0, log.Unmap(0, a)), a, 1e-9);
  EXPECT_NEAR(log.Map(1, log.Unmap(1, -0.25)), -0.25, 1e-12);
  EXPECT_THROW(ActionMap({{"bad", -1, 1, ActionScale::kLog}}), std::invalid_argument);
  EXPECT_THROW(ActionMap({{"bad", 1, 1, ActionScale::kLinear}}), std::invalid_argument);
}

TEST(Policy, FileRoundTripGivesIdenticalActions) {
  const Policy p = RandomPolicy(ActionMap({{"K_DC", 0.3, 3, ActionScale::kLog},
                                           {"K_A", 0, 0.05, ActionScale::kLinear},
                                           {"K_I", 0.5, 100, ActionScale::kLog},
                                           {"K_g", -2, -0.02, ActionScale::kLog}}),
                                11);
  const std::string path = (std::filesystem::temp_directory_path() / "aeropilot_policy_test.apck").string();
  p.Save(path);
  const Policy q = Policy::Load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(q.action_mode(), "gains");
  EXPECT_EQ(q.info()["note"], "test");
  const double deg = std::numbers::pi / 180;
  for (const std::vector<double>& obs : {std::vector<double>{0.0, 3.0, 10000.0},
                                        std::vector<double>{15 * deg, 3.5, 8000.0},
                                        std::vector<double>{-20 * deg, 2.0, 14000.0}}) {
    const auto a = p.Act(obs), b = q.Act(obs);
    ASSERT_EQ(a.size(), 4u);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a[i], b[i]);
    EXPECT_GT(a[0], 0.0);
    EXPECT_LT(a[3], 0.0);
  }
}

TEST(Policy, ActMatchesAHandForwardPass) {
  const Policy p = RandomPolicy(ActionMap::PaperGains(), 5);
  const std::vector<double> obs = {0.1, 2.5, 9000.0};
  Eigen::VectorXf x(3);
  x << float(0.1 / (20 * std::numbers::pi / 180)), float(2.5 / 4), float(9000.0 / 14000);
  const auto& w = p.actor().params().weights;
  const auto& b = p.actor().params().biases;
  Eigen::VectorXf h1 = (w[0] * x + b[0]).cwiseMax(0.0f);
  Eigen::VectorXf h2 = (w[1] * h1 + b[1]).cwiseMax(0.0f);
  Eigen::VectorXf u = (w[2] * h2 + b[2]).array().tanh();
  const auto a = p.Act(obs);
  const double max[4] = {3, 0.05, 100, 2};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], max[i] * u(i), 1e-5 * max[i]);
}

TEST(Policy, BadBytesGiveClearErrors) {
  const std::string good = RandomPolicy(ActionMap::PaperGains(), 1).ToBytes();
  auto message = [](std::string_view bytes) {
    try {
      Policy::FromBytes(bytes);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("not a checkpoint at all").find("bad magic"), std::string::npos);
  EXPECT_NE(message(good.substr(0, 20)).find("truncated header"), std::string::npos);
  EXPECT_NE(message(good.substr(0, good.size() - 8)).find("runs past the end"), std::string::npos);
  // A state archive without the policy part.
  TensorArchive empty;
  EXPECT_NE(message(empty.Serialize()).find("no 'policy' metadata"), std::string::npos);
  EXPECT_THROW(Policy::Load("/nonexistent/dir/x.apck"), std::runtime_error);
  // Wrong observation length.
  const Policy p = Policy::FromBytes(good);
  EXPECT_THROW(p.Act(std::vector<double>{1.0, 2.0}), std::invalid_argument);
}

TEST(TensorArchive, KeepsF64AndMetadata) {
  TensorArchive a;
  a.metadata()["x"] = {1, 2, 3};
  const double v[3] = {1.5, -2.25, 1e300};
  a.AddF64("v", {3}, v);
  const TensorArchive b = TensorArchive::Parse(a.Serialize());
  EXPECT_EQ(b.F64("v", {3}), (std::vector<double>{1.5, -2.25, 1e300}));
  EXPECT_EQ(b.metadata()["x"][2], 3);
  EXPECT_THROW(b.F32("v", {3}), std::runtime_error);
  EXPECT_THROW(b.F64("v", {4}), std::runtime_error);
}

}  // namespace
}  // namespace aeropilot::nn
