// Checkpoint decoding under hostile input (issue 13): every declared size is
// bounded by CheckpointLimits and checked against the bytes present before it
// is allocated; tensors may not share bytes; counts that overflow are refused
// without undefined behaviour; messages name the limit and stay short; file
// reads take only regular files, never block on a FIFO and are size-capped.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>

#include "nn/policy.h"

namespace aeropilot::nn {
namespace {

const std::string kSource = AEROPILOT_SOURCE_DIR;

// A container with this JSON header and data section (the length filled in).
std::string Container(const nlohmann::json& header, const std::string& data = "") {
  const std::string text = header.dump();
  const uint64_t length = text.size();
  std::string out(kArchiveMagic, 8);
  out.append(reinterpret_cast<const char*>(&length), 8);
  return out + text + data;
}

nlohmann::json Header(nlohmann::json tensors, nlohmann::json metadata = nlohmann::json::object()) {
  return {{"format", "aeropilot-checkpoint"}, {"version", 1}, {"metadata", metadata},
          {"tensors", tensors}};
}

// A policy header declaring `layers`, with no tensors at all.
nlohmann::json PolicyMetadata(std::vector<int64_t> layers) {
  nlohmann::json map = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) map.push_back({{"name", "k"}, {"low", -1.0}, {"high", 1.0}});
  return {{"format_version", 2},
          {"policy",
           {{"layers", layers},
            {"action_mode", "gains"},
            {"decision_interval", 1},
            {"normalisation", {{"offset", {0, 0, 0}}, {"scale", {1, 1, 1}}}},
            {"action_map", map}}}};
}

::testing::AssertionResult Refused(const absl::Status& s, absl::StatusCode code,
                                   absl::string_view text) {
  if (s.code() == code && s.message().find(text) != absl::string_view::npos &&
      s.message().size() < 400)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << s << " (wanted " << absl::StatusCodeToString(code)
                                       << " containing '" << text << "', under 400 characters)";
}

TEST(CheckpointLimits, TheShippedCheckpointsDecodeUnderTheDefaults) {
  for (const char* f : {"/tests/data/checkpoints/v1_gains_actor.apck",
                        "/docs/data/policies/aeropilot_seed1_final_actor.apck",
                        "/tests/data/checkpoints/v1_paper_actor.apck",
                        "/docs/data/policies/paper_seed1_final_actor.apck"}) {
    EXPECT_TRUE(Policy::Load(kSource + f).ok()) << f;
  }
}

// Issue 13's 570-byte request: a layer of tens of millions of units was
// zero-filled before the tensors were looked for (955 MB peak).
TEST(CheckpointLimits, ALayerBombIsRefusedNamingTheLimit) {
  const std::string wide = Container(Header(nlohmann::json::array(), PolicyMetadata({3, 30'000'000, 4})));
  EXPECT_LT(wide.size(), 600u);
  EXPECT_TRUE(Refused(Policy::FromBytes(wide).status(), absl::StatusCode::kResourceExhausted,
                      "a layer of 30000000 units exceeds the limit of 4096 (max_layer_width)"));
  const std::string many = Container(Header(nlohmann::json::array(), PolicyMetadata({3, 4096, 4096, 4})));
  EXPECT_TRUE(Refused(Policy::FromBytes(many).status(), absl::StatusCode::kResourceExhausted,
                      "16814084 parameters exceed the limit of 4194304 (max_parameters)"));
  // Within the limits, but the tensors are not there: refused before the
  // network (1,000 x 1,000) is allocated, by what is missing.
  const std::string absent = Container(Header(nlohmann::json::array(), PolicyMetadata({3, 1000, 1000, 4})));
  EXPECT_TRUE(Refused(Policy::FromBytes(absent).status(), absl::StatusCode::kInvalidArgument,
                      "tensor 'actor/w0' is missing"));
  // Layers beyond what max_tensors could hold.
  std::vector<int64_t> deep(600, 1);
  EXPECT_TRUE(Refused(Policy::FromBytes(Container(Header(nlohmann::json::array(), PolicyMetadata(deep)))).status(),
                      absl::StatusCode::kResourceExhausted, "(max_tensors)"));
  // The limits are the caller's: a narrower reader refuses a real actor.
  CheckpointLimits narrow;
  narrow.max_layer_width = 32;
  const absl::StatusOr<Policy> real =
      Policy::Load(kSource + "/tests/data/checkpoints/v1_gains_actor.apck", narrow);
  EXPECT_TRUE(Refused(real.status(), absl::StatusCode::kResourceExhausted, "(max_layer_width)"));
}

// Issue 13's 1.25 MB request: many entries over one byte range, each copied.
TEST(CheckpointLimits, TensorsThatShareBytesAreRefused) {
  const std::string data(4000, '\0');
  nlohmann::json tensors = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    tensors.push_back({{"name", "t" + std::to_string(i)}, {"dtype", "f32"}, {"shape", {1000}}, {"offset", 0}});
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(tensors), data)).status(),
                      absl::StatusCode::kInvalidArgument, "overlap in the data section"));
  // Partly overlapping ranges too; touching ones are fine.
  const nlohmann::json partly = {{{"name", "a"}, {"dtype", "f32"}, {"shape", {500}}, {"offset", 0}},
                                 {{"name", "b"}, {"dtype", "f64"}, {"shape", {10}}, {"offset", 1996}}};
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(partly), data)).status(),
                      absl::StatusCode::kInvalidArgument, "tensors 'a' and 'b' overlap"));
  const nlohmann::json touching = {{{"name", "a"}, {"dtype", "f32"}, {"shape", {500}}, {"offset", 0}},
                                   {{"name", "b"}, {"dtype", "f64"}, {"shape", {10}}, {"offset", 2000}}};
  EXPECT_TRUE(TensorArchive::Parse(Container(Header(touching), data)).ok());
}

TEST(CheckpointLimits, ShapesAndOffsetsThatOverflowAreMalformedNotUndefined) {
  const std::string data(64, '\0');
  auto parse = [&](nlohmann::json entry) {
    return TensorArchive::Parse(Container(Header(nlohmann::json::array({entry})), data)).status();
  };
  const int64_t big = int64_t{1} << 62;
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f64"}, {"shape", {big, big, 4}}, {"offset", 0}}),
                      absl::StatusCode::kInvalidArgument, "whose byte count overflows 64 bits"));
  // Overflowing only once multiplied by the dtype's width.
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f64"}, {"shape", {big}}, {"offset", 0}}),
                      absl::StatusCode::kInvalidArgument, "overflows 64 bits"));
  // A zero dim does not hide the others from the overflow check's arithmetic.
  EXPECT_TRUE(parse({{"name", "x"}, {"dtype", "f32"}, {"shape", {0, big, big}}, {"offset", 0}}).ok());
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f32"}, {"shape", {UINT64_MAX}}, {"offset", 0}}),
                      absl::StatusCode::kInvalidArgument, "beyond int64"));
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f32"}, {"shape", {4}}, {"offset", INT64_MAX}}),
                      absl::StatusCode::kInvalidArgument, "runs past the end of the data section"));
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f32"}, {"shape", {4}}, {"offset", UINT64_MAX}}),
                      absl::StatusCode::kInvalidArgument, "offset missing, negative or not an integer"));
  // 2^61 f32 elements: count x 4 fits in 64 bits but not in the 64 bytes sent.
  EXPECT_TRUE(Refused(parse({{"name", "x"}, {"dtype", "f32"}, {"shape", {int64_t{1} << 61}}, {"offset", 0}}),
                      absl::StatusCode::kInvalidArgument, "runs past the end of the data section"));
}

TEST(CheckpointLimits, SizesOverTheLimitsAreResourceExhaustedNamingThem) {
  CheckpointLimits small;
  small.max_bytes = 1000;
  small.max_header_bytes = 400;
  small.max_header_depth = 5;
  small.max_tensors = 2;
  small.max_decoded_bytes = 100;
  EXPECT_TRUE(Refused(TensorArchive::Parse(std::string(1001, 'x'), small).status(),
                      absl::StatusCode::kResourceExhausted, "size 1001 exceeds the limit of 1000 (max_bytes)"));
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(nlohmann::json::array(), {{"pad", std::string(500, 'p')}})), small).status(),
                      absl::StatusCode::kResourceExhausted, "(max_header_bytes)"));
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(nlohmann::json::array(), {{"a", {{{{{1}}}}}}})), small).status(),
                      absl::StatusCode::kResourceExhausted, "header nesting depth 7 exceeds the limit of 5 (max_header_depth)"));
  // Brackets inside strings do not count as nesting.
  EXPECT_TRUE(TensorArchive::Parse(Container(Header(nlohmann::json::array(), {{"a", "[[[[[[[[{{{{"}})), small).ok());
  nlohmann::json three = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    three.push_back({{"name", "t" + std::to_string(i)}, {"dtype", "f32"}, {"shape", {1}}, {"offset", 4 * i}});
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(three), std::string(12, '\0')), small).status(),
                      absl::StatusCode::kResourceExhausted, "tensor count 3 exceeds the limit of 2 (max_tensors)"));
  const nlohmann::json big = {{{"name", "t"}, {"dtype", "f64"}, {"shape", {13}}, {"offset", 0}}};
  EXPECT_TRUE(Refused(TensorArchive::Parse(Container(Header(big), std::string(104, '\0')), small).status(),
                      absl::StatusCode::kResourceExhausted, "tensor data of 104 exceeds the limit of 100 (max_decoded_bytes)"));
  // The default of Parse is for a process's own files: larger, still bounded.
  EXPECT_TRUE(TensorArchive::Parse(Container(Header(big), std::string(104, '\0'))).ok());
  // A deep header under the default depth of Policy's limits: refused, no stack overflow.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  std::string bomb(kArchiveMagic, 8);
  const uint64_t n = deep.size();
  bomb.append(reinterpret_cast<const char*>(&n), 8);
  EXPECT_TRUE(Refused(Policy::FromBytes(bomb + deep).status(), absl::StatusCode::kResourceExhausted,
                      "(max_header_depth)"));
}

TEST(CheckpointLimits, MessagesQuoteAtMostAShortPieceOfTheInput) {
  const std::string name(100000, 'n');
  const nlohmann::json t = {{{"name", name}, {"dtype", std::string(100000, 'd')}, {"shape", {1}}, {"offset", 0}}};
  const absl::Status s = TensorArchive::Parse(Container(Header(t), "abcd")).status();
  EXPECT_TRUE(Refused(s, absl::StatusCode::kInvalidArgument, "(100000 characters)"));
  nlohmann::json meta = PolicyMetadata({3, 4});
  meta["policy"]["layers"][1] = std::string(100000, 'w');
  EXPECT_TRUE(Refused(Policy::FromBytes(Container(Header(nlohmann::json::array(), meta))).status(),
                      absl::StatusCode::kInvalidArgument, "policy.layers: \"wwww"));
}

class FileReads : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("aeropilot_file_reads_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(FileReads, DevicesAndFifosAreRefusedWithoutBlocking) {
  EXPECT_TRUE(Refused(ReadFileBytes("/dev/zero", 1 << 20).status(), absl::StatusCode::kInvalidArgument,
                      "'/dev/zero' is not a regular file"));
  const std::string fifo = (dir_ / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // No writer ever opens it: a blocking open() would never return.
  EXPECT_TRUE(Refused(Policy::Load(fifo).status(), absl::StatusCode::kInvalidArgument,
                      "is not a regular file"));
  EXPECT_TRUE(Refused(ReadFileBytes(dir_.string(), 1 << 20).status(), absl::StatusCode::kInvalidArgument,
                      "is not a regular file"));
}

TEST_F(FileReads, AFileOverTheCapIsRefusedBeforeItIsRead) {
  const std::string path = (dir_ / "big.apck").string();
  ASSERT_TRUE(WriteFileAtomically(path, std::string(5000, 'x')).ok());
  EXPECT_TRUE(Refused(ReadFileBytes(path, 4999).status(), absl::StatusCode::kResourceExhausted,
                      "larger than the limit of 4999 bytes"));
  EXPECT_EQ(ReadFileBytes(path, 5000).value().size(), 5000u);
  CheckpointLimits small;
  small.max_bytes = 100;
  EXPECT_TRUE(Refused(Policy::Load(kSource + "/tests/data/checkpoints/v1_gains_actor.apck", small).status(),
                      absl::StatusCode::kResourceExhausted, "larger than the limit of 100 bytes"));
}

}  // namespace
}  // namespace aeropilot::nn
