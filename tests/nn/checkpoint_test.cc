// Policy checkpoints: round trip, action maps, format versions (a version-1
// file loads with decision interval 1), and errors that name what is wrong
// for corrupted and truncated files.
#include <cmath>
#include <filesystem>
#include <numbers>

#include <cstring>
#include <functional>

#include <gtest/gtest.h>

#include "nn/policy.h"

namespace aeropilot::nn {
namespace {

// Written by aeropilot-train before the format recorded the decision
// interval (docs/data/policies/aeropilot_seed1_final_actor.apck, format 1).
const std::string kVersion1Actor =
    std::string(AEROPILOT_SOURCE_DIR) + "/tests/data/checkpoints/v1_gains_actor.apck";

ActionMap Dims(std::vector<ActionDimension> dims) { return ActionMap::Create(std::move(dims)).value(); }

Policy RandomPolicy(ActionMap map, uint64_t seed, int decision_interval = 1) {
  std::mt19937_64 rng(seed);
  Mlp actor({3, 64, 64, 4}, OutputActivation::kTanh);
  actor.Initialise(rng);
  for (auto& b : actor.params().biases) b.setRandom();
  return Policy::Create(ObservationNormaliser::PaperGains(), actor, std::move(map),
                        ActionMode::kGains, decision_interval, {{"note", "test"}})
      .value();
}

// The message of a failed parse ("ok" if it did not fail).
std::string ErrorOf(std::string_view bytes) {
  const absl::StatusOr<Policy> p = Policy::FromBytes(bytes);
  if (p.ok()) return "ok";
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << p.status();
  return std::string(p.status().message());
}

// `bytes` with its metadata changed by `edit`.
std::string EditMetadata(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  TensorArchive a = TensorArchive::Parse(bytes).value();
  edit(a.metadata());
  return a.Serialize();
}

// Whether `message` contains `text`, showing the message when not.
::testing::AssertionResult Has(absl::string_view message, absl::string_view text) {
  if (message.find(text) != absl::string_view::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << message << "' does not contain '" << text << "'";
}

// `bytes` with its JSON header changed by `edit` (the length field fixed up).
std::string EditHeader(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  uint64_t length = 0;
  std::memcpy(&length, bytes.data() + 8, 8);
  nlohmann::json header = nlohmann::json::parse(bytes.substr(16, length));
  edit(header);
  const std::string text = header.dump();
  const uint64_t new_length = text.size();
  std::string out = bytes.substr(0, 8);
  out.append(reinterpret_cast<const char*>(&new_length), 8);
  return out + text + bytes.substr(16 + length);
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
  const ActionMap log = Dims({{"K_I", 0.5, 100, ActionScale::kLog}, {"K_g", -2, -0.02, ActionScale::kLog}});
  EXPECT_NEAR(log.Map(0, -1), 0.5, 1e-12);
  EXPECT_NEAR(log.Map(0, 1), 100, 1e-9);
  EXPECT_NEAR(log.Map(0, 0), std::sqrt(50.0), 1e-9);  // geometric midpoint
  EXPECT_NEAR(log.Map(1, -1), -2, 1e-12);
  EXPECT_NEAR(log.Map(1, 1), -0.02, 1e-12);
  for (double a : {0.7, 5.0, 42.0}) EXPECT_NEAR(log.Map(0, log.Unmap(0, a)), a, 1e-9);
  EXPECT_NEAR(log.Map(1, log.Unmap(1, -0.25)), -0.25, 1e-12);
  EXPECT_TRUE(Has(ActionMap::Create({{"bad", -1, 1, ActionScale::kLog}}).status().message(), "action_map[0] (bad): a log scale needs nonzero bounds"));
  EXPECT_TRUE(Has(ActionMap::Create({{"K", 0, 1, ActionScale::kLinear}, {"flat", 1, 1, ActionScale::kLinear}})
                  .status()
                  .message(), "action_map[1] (flat): need finite low < high"));
}

TEST(ObservationNormaliser, RejectsBadScalesNamingTheEntry) {
  EXPECT_TRUE(Has(ObservationNormaliser::Create({0, 0}, {1, 0}).status().message(), "normalisation.scale[1]"));
  EXPECT_TRUE(Has(ObservationNormaliser::Create({0}, {1, 2}).status().message(), "offset has 1 entries, scale 2"));
  EXPECT_TRUE(Has(ObservationNormaliser::FromJson({{"offset", {0}}}).status().message(), "normalisation.scale: missing"));
}

TEST(Policy, FileRoundTripKeepsActionsModeAndDecisionInterval) {
  const Policy p = RandomPolicy(Dims({{"K_DC", 0.3, 3, ActionScale::kLog},
                                      {"K_A", 0, 0.05, ActionScale::kLinear},
                                      {"K_I", 0.5, 100, ActionScale::kLog},
                                      {"K_g", -2, -0.02, ActionScale::kLog}}),
                                11, /*decision_interval=*/10);
  const std::string path = (std::filesystem::temp_directory_path() / "aeropilot_policy_test.apck").string();
  ASSERT_TRUE(p.Save(path).ok());
  const absl::StatusOr<Policy> q = Policy::Load(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->action_mode(), ActionMode::kGains);
  EXPECT_EQ(q->decision_interval(), 10);
  EXPECT_EQ(q->info()["note"], "test");
  const double deg = std::numbers::pi / 180;
  for (const std::vector<double>& obs : {std::vector<double>{0.0, 3.0, 10000.0},
                                        std::vector<double>{15 * deg, 3.5, 8000.0},
                                        std::vector<double>{-20 * deg, 2.0, 14000.0}}) {
    const auto a = p.Act(obs), b = q->Act(obs);
    ASSERT_EQ(a.size(), 4u);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a[i], b[i]);
    EXPECT_GT(a[0], 0.0);
    EXPECT_LT(a[3], 0.0);
  }
}

TEST(Policy, WritesFormatVersion2WithTheDecisionInterval) {
  const std::string bytes = RandomPolicy(ActionMap::PaperGains(), 2, 7).ToBytes();
  const TensorArchive a = TensorArchive::Parse(bytes).value();
  EXPECT_EQ(a.metadata()["format_version"], 2);
  EXPECT_EQ(a.metadata()["kind"], kPolicyKind);
  EXPECT_EQ(a.metadata()["policy"]["decision_interval"], 7);
  EXPECT_EQ(a.metadata()["policy"]["action_mode"], "gains");
}

TEST(Policy, Version1CheckpointLoadsWithDecisionInterval1) {
  const absl::StatusOr<Policy> p = Policy::Load(kVersion1Actor);
  ASSERT_TRUE(p.ok()) << p.status();
  const TensorArchive raw = TensorArchive::Load(kVersion1Actor).value();
  ASSERT_FALSE(raw.metadata().contains("format_version"));  // really the old format
  EXPECT_EQ(p->decision_interval(), 1);
  EXPECT_EQ(p->action_mode(), ActionMode::kGains);
  EXPECT_EQ(p->observation_size(), 3);
  EXPECT_EQ(p->action_size(), 4);
  EXPECT_EQ(p->info()["episode"], 1000);
  // The numpy loader's actions for these observations (client/python, an
  // independent reading of the same format).
  const std::vector<double> a = p->Act(std::vector<double>{0.0, 3.0, 10000.0});
  const double expected[4] = {1.0170195213974753, 0.00977108124938997, 6.06003693478907,
                              -0.24982505800696844};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], expected[i], 1e-5 * std::abs(expected[i]));
  // Saved again it is a version-2 file of interval 1 with the same actor.
  const absl::StatusOr<Policy> again = Policy::FromBytes(p->ToBytes());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->decision_interval(), 1);
  EXPECT_EQ(again->Act(std::vector<double>{0.0, 3.0, 10000.0}), a);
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

TEST(Policy, CreateRejectsPartsThatDisagree) {
  Mlp actor({3, 8, 4}, OutputActivation::kTanh);
  EXPECT_TRUE(Has(Policy::Create(ObservationNormaliser::Identity(6), actor, ActionMap::PaperGains(),
                             ActionMode::kGains, 1)
                  .status()
                  .message(), "policy.normalisation: 6 entries for an actor with 3 inputs"));
  EXPECT_TRUE(Has(Policy::Create(ObservationNormaliser::PaperGains(), actor, ActionMap::Fin(),
                             ActionMode::kGains, 1)
                  .status()
                  .message(), "policy.action_map: 1 dimensions for an actor with 4 outputs"));
  EXPECT_TRUE(Has(Policy::Create(ObservationNormaliser::PaperGains(), actor, ActionMap::PaperGains(),
                             ActionMode::kGains, 0)
                  .status()
                  .message(), "policy.decision_interval: 0"));
  EXPECT_TRUE(Has(Policy::Create(ObservationNormaliser::PaperGains(),
                             Mlp({3, 8, 4}, OutputActivation::kLinear), ActionMap::PaperGains(),
                             ActionMode::kGains, 1)
                  .status()
                  .message(), "output activation must be tanh"));
}

TEST(Policy, CorruptedFilesNameWhatIsWrong) {
  const std::string good = RandomPolicy(ActionMap::PaperGains(), 1, 10).ToBytes();
  ASSERT_EQ(ErrorOf(good), "ok");
  EXPECT_TRUE(Has(ErrorOf("not a checkpoint at all"), "bad magic"));
  std::string wrong_container = good;
  const size_t at = wrong_container.find("\"version\":1");
  ASSERT_NE(at, std::string::npos);
  wrong_container[at + 10] = '7';
  EXPECT_TRUE(Has(ErrorOf(wrong_container), "header.version: 7"));
  std::string not_json = good;
  not_json[16] = '#';
  EXPECT_TRUE(Has(ErrorOf(not_json), "header is not JSON"));
  // A state archive without the policy part.
  EXPECT_TRUE(Has(ErrorOf(TensorArchive().Serialize()), "no 'policy' metadata"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["format_version"] = 3; })), "metadata.format_version: 3 is not supported"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["format_version"] = "2"; })), "metadata.format_version: \"2\" is not an integer"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"].erase("decision_interval"); })), "policy.decision_interval: missing"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["decision_interval"] = 0; })), "policy.decision_interval: 0 is not >= 1"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["action_mode"] = "wing"; })), "policy.action_mode: \"wing\" is not gains|fin"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["layers"] = {3, 64, 65, 4}; })), "tensor 'actor/w1' has shape [64,64], expected [65,64]"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["layers"] = {3, 0, 4}; })), "policy.layers: 0 is not a layer size"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["normalisation"]["scale"][2] = -1; })), "policy.normalisation.scale[2]"));
  EXPECT_TRUE(Has(ErrorOf(EditMetadata(good, [](auto& m) { m["policy"]["action_map"][1].erase("high"); })), "policy.action_map[1].high: missing"));
  // The tensor table itself damaged.
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h["tensors"][0]["offset"] = 1 << 30; })),
                  "runs past the end of the data section"));
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h["tensors"][1]["dtype"] = "f16"; })),
                  "has dtype f16 (f32 or f64)"));
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h["tensors"][0]["shape"] = {-1, 3}; })),
                  "negative or non-integer dim"));
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h["tensors"][2].erase("offset"); })),
                  "offset missing"));
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h.erase("tensors"); })),
                  "header.tensors: missing"));
  EXPECT_TRUE(Has(ErrorOf(EditHeader(good, [](auto& h) { h["format"] = "other"; })),
                  "header.format"));
}

TEST(Policy, EveryTruncationFailsNamingTheCut) {
  const std::string good = RandomPolicy(ActionMap::PaperGains(), 3, 2).ToBytes();
  uint64_t header = 0;
  std::memcpy(&header, good.data() + 8, 8);
  EXPECT_TRUE(Has(ErrorOf(good.substr(0, 12)), "truncated header (12 bytes"));
  EXPECT_TRUE(Has(ErrorOf(good.substr(0, 20)), "truncated header (the header is"));
  EXPECT_TRUE(Has(ErrorOf(good.substr(0, good.size() - 8)), "tensor 'actor/w2' runs past the end"));
  for (size_t n = 0; n < good.size(); n += 97) {
    const std::string message = ErrorOf(good.substr(0, n));
    if (n < 8) EXPECT_TRUE(Has(message, "bad magic")) << n;
    else if (n < 16 + header) EXPECT_TRUE(Has(message, "truncated header")) << n;
    else EXPECT_TRUE(Has(message, "runs past the end of the data section")) << n;
  }
}

TEST(Policy, MissingFileNamesThePath) {
  const absl::StatusOr<Policy> p = Policy::Load("/nonexistent/dir/x.apck");
  EXPECT_EQ(p.status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(Has(p.status().message(), "/nonexistent/dir/x.apck"));
  const std::string path = (std::filesystem::temp_directory_path() / "aeropilot_truncated.apck").string();
  const std::string good = RandomPolicy(ActionMap::PaperGains(), 4).ToBytes();
  ASSERT_TRUE(WriteFileAtomically(path, good.substr(0, good.size() / 2)).ok());
  const absl::StatusOr<Policy> cut = Policy::Load(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(Has(cut.status().message(), path + ": checkpoint: tensor"));
}

TEST(TensorArchive, KeepsF64AndMetadataAndNamesMismatches) {
  TensorArchive a;
  a.metadata()["x"] = {1, 2, 3};
  const double v[3] = {1.5, -2.25, 1e300};
  a.AddF64("v", {3}, v);
  const TensorArchive b = TensorArchive::Parse(a.Serialize()).value();
  EXPECT_EQ(b.F64("v", {3}).value(), (std::vector<double>{1.5, -2.25, 1e300}));
  EXPECT_EQ(b.metadata()["x"][2], 3);
  EXPECT_TRUE(Has(b.F32("v", {3}).status().message(), "tensor 'v' is f64, expected f32"));
  EXPECT_TRUE(Has(b.F64("v", {4}).status().message(), "tensor 'v' has shape [3], expected [4]"));
  EXPECT_TRUE(Has(b.F64("w", {3}).status().message(), "tensor 'w' is missing"));
  EXPECT_TRUE(Has(b.Shape("w").status().message(), "tensor 'w' is missing"));
  EXPECT_EQ(b.Shape("v").value(), (std::vector<int64_t>{3}));
  // ReadParameters leaves the target unchanged when a tensor is missing.
  Mlp m({2, 3, 1}, OutputActivation::kLinear);
  m.params().biases[0].setConstant(5.0f);
  EXPECT_FALSE(b.ReadParameters("net/", &m.params()).ok());
  EXPECT_EQ(m.params().biases[0](0), 5.0f);
}

}  // namespace
}  // namespace aeropilot::nn
