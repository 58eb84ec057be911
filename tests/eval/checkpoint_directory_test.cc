// Policy.checkpoint_path confined to --checkpoint-dir (issue 13, class 2): both
// resolutions (openat2 and the per-component fallback) read files inside the
// directory and nothing else, never follow a link, never block on a FIFO, cap
// the size before reading, and answer "missing", "a link out", "a FIFO" and
// "a directory" with one message that carries no errno text.
#include "server/eval/checkpoint_directory.h"

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace aeropilot::eval {
namespace {

namespace fs = std::filesystem;

class CheckpointDirectoryTest : public ::testing::TestWithParam<CheckpointDirectory::Resolution> {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("aeropilot_ckpt_dir_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "runs" / "a");
    fs::create_directories(root_ / "outside");
    Write(root_ / "runs" / "a" / "actor.apck", "inside");
    Write(root_ / "outside" / "secret", "outside");
    fs::create_symlink(root_ / "outside" / "secret", root_ / "runs" / "link");
    fs::create_directory_symlink(root_ / "outside", root_ / "runs" / "dirlink");
    ASSERT_EQ(::mkfifo((root_ / "runs" / "fifo").c_str(), 0600), 0);
    dir_ = CheckpointDirectory::Open((root_ / "runs").string(), GetParam()).value();
  }
  void TearDown() override { fs::remove_all(root_); }
  static void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  absl::StatusOr<std::string> Read(const std::string& path, uint64_t max = 1 << 20) {
    return dir_->Read(path, max);
  }

  fs::path root_;
  std::shared_ptr<const CheckpointDirectory> dir_;
};

TEST_P(CheckpointDirectoryTest, ReadsFilesInsideByRelativeOrOwnAbsolutePath) {
  EXPECT_EQ(Read("a/actor.apck").value(), "inside");
  EXPECT_EQ(Read("./a//actor.apck").value(), "inside");
  EXPECT_EQ(Read((root_ / "runs" / "a" / "actor.apck").string()).value(), "inside");
}

TEST_P(CheckpointDirectoryTest, PathsOutsideAreRefusedFromTheirTextAlone) {
  for (const std::string p : {std::string("../outside/secret"), std::string("a/../../outside/secret"),
                              (root_ / "outside" / "secret").string(), std::string("/etc/shadow"),
                              std::string("/nonexistent/x"), std::string(""), std::string("."),
                              std::string("a\0b", 3)}) {
    const absl::Status s = Read(p).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << p << ": " << s;
    EXPECT_NE(s.message().find("must name a file inside the checkpoint directory"), std::string::npos) << s;
  }
  // Whether the outside file exists makes no difference to the answer.
  auto after_path = [](const absl::Status& st) {
    return std::string(st.message().substr(st.message().find("' ")));
  };
  EXPECT_EQ(after_path(Read("/etc/shadow").status()), after_path(Read("/etc/no-such-file").status()));
}

TEST_P(CheckpointDirectoryTest, MissingLinksFifosAndDirectoriesGetOneMessage) {
  const std::string tail =
      " is not a readable regular file in the checkpoint directory (missing, unreadable, not a "
      "regular file, or reached through a symbolic link)";
  for (const std::string p : {"missing.apck", "link", "dirlink/secret", "fifo", "a", "a/actor.apck/x"}) {
    const absl::Status s = Read(p).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << p;
    EXPECT_EQ(s.message(), "policy.checkpoint_path: '" + p + "'" + tail) << p;
  }
}

TEST_P(CheckpointDirectoryTest, AFileOverTheCapIsResourceExhaustedNamingTheLimit) {
  const absl::Status s = Read("a/actor.apck", 5).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("larger than the checkpoint limit of 5 bytes (max_bytes, --max-checkpoint-mb)"),
            std::string::npos)
      << s;
  EXPECT_TRUE(Read("a/actor.apck", 6).ok());
}

TEST(CheckpointDirectory, OpenNamesTheFlag) {
  const absl::Status s = CheckpointDirectory::Open("/nonexistent/runs").status();
  EXPECT_NE(s.message().find("--checkpoint-dir"), std::string::npos) << s;
}

INSTANTIATE_TEST_SUITE_P(Resolutions, CheckpointDirectoryTest,
                         ::testing::Values(CheckpointDirectory::Resolution::kOpenat2,
                                           CheckpointDirectory::Resolution::kPerComponent));

}  // namespace
}  // namespace aeropilot::eval
