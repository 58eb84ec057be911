// rpc/server_limits.h: the transport limits' checks name their flag, and the
// flags set the fields.
#include <gtest/gtest.h>

#include <cmath>
#include <iterator>

#include <CLI/CLI.hpp>

#include "rpc/server_limits.h"

namespace aeropilot::rpc {
namespace {

bool RefusedNaming(const ServerLimits& limits, const std::string& flag,
                   uint64_t max_message_bytes = 4 << 20) {
  const absl::Status status = ValidateServerLimits(limits, max_message_bytes);
  return status.code() == absl::StatusCode::kInvalidArgument &&
         status.message().rfind(flag + ":", 0) == 0;
}

TEST(ServerLimits, DefaultsAreValidForBothServersMessageSizes) {
  EXPECT_TRUE(ValidateServerLimits(ServerLimits{}, 64u << 20).ok());
  ServerLimits eval;
  eval.max_unsent_bytes_per_connection = 256ull << 20;
  eval.max_unsent_bytes = 768ull << 20;
  EXPECT_TRUE(ValidateServerLimits(eval, 256u << 20).ok());
}

TEST(ServerLimits, BadSettingsNameTheirFlag) {
  ServerLimits l;
  l.max_connections = 0;
  EXPECT_TRUE(RefusedNaming(l, "--max-connections"));
  l = {};
  l.max_calls = 0;
  EXPECT_TRUE(RefusedNaming(l, "--max-calls"));
  l = {};
  l.max_health_watches = l.max_calls + 1;
  EXPECT_TRUE(RefusedNaming(l, "--max-health-watches"));
  l = {};
  l.max_streams_per_connection = 0;
  EXPECT_TRUE(RefusedNaming(l, "--max-streams-per-connection"));
  l = {};
  // A budget below one message could never send that message.
  l.max_unsent_bytes_per_connection = 1 << 20;
  EXPECT_TRUE(RefusedNaming(l, "--max-unsent-bytes-per-connection", 4 << 20));
  l = {};
  l.max_unsent_bytes = l.max_unsent_bytes_per_connection - 1;
  EXPECT_TRUE(RefusedNaming(l, "--max-unsent-bytes"));
  l = {};
  l.max_connection_idle_s = 0;
  EXPECT_TRUE(RefusedNaming(l, "--max-connection-idle-s"));
  l = {};
  l.keepalive_time_s = 0.5;
  EXPECT_TRUE(RefusedNaming(l, "--keepalive-time-s"));
  l = {};
  l.max_connection_age_s = -1;
  EXPECT_TRUE(RefusedNaming(l, "--max-connection-age-s"));
}

TEST(ServerLimits, FlagsSetTheFields) {
  CLI::App app;
  ServerLimits l;
  AddServerLimitFlags(app, &l);
  const char* argv[] = {"server", "--max-connections", "7", "--max-calls", "9",
                        "--max-health-watches", "3", "--max-connection-idle-s", "inf",
                        "--max-unsent-bytes", "1000000000", "--fd-reserve", "5"};
  app.parse(static_cast<int>(std::size(argv)), argv);
  EXPECT_EQ(l.max_connections, 7u);
  EXPECT_EQ(l.max_calls, 9u);
  EXPECT_EQ(l.max_health_watches, 3u);
  EXPECT_TRUE(std::isinf(l.max_connection_idle_s));
  EXPECT_EQ(l.max_unsent_bytes, 1000000000u);
  EXPECT_EQ(l.fd_reserve, 5u);
  EXPECT_TRUE(ValidateServerLimits(l, 4 << 20).ok());
  const std::string text = DescribeServerLimits(l);
  EXPECT_NE(text.find("7 connections"), std::string::npos) << text;
  EXPECT_NE(text.find("idle close never"), std::string::npos) << text;
}

}  // namespace
}  // namespace aeropilot::rpc
