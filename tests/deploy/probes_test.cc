// The deployment probes against a real in-process env server: the health
// check the image's HEALTHCHECK runs, and the name resolution the Stats
// reader uses to reach every replica.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>

#include "deploy/probes/health_check.h"
#include "deploy/probes/resolve_addresses.h"
#include "server/env/env_server.h"

namespace {

using aeropilot::deploy::CheckHealth;
using aeropilot::deploy::ResolveAddresses;
using std::chrono::milliseconds;

class ProbesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    aeropilot::env::EnvServerConfig config;
    config.address = "127.0.0.1:0";
    config.threads = 1;
    server_ = std::make_unique<aeropilot::env::EnvServer>(config);
    std::string error;
    ASSERT_TRUE(server_->Start(&error)) << error;
  }
  std::unique_ptr<aeropilot::env::EnvServer> server_;
};

TEST_F(ProbesTest, ServingServerPassesForTheServerAndItsService) {
  EXPECT_TRUE(CheckHealth(server_->address(), "", milliseconds(3000)).serving);
  const auto result = CheckHealth(server_->address(), "aeropilot.v1.EnvService", milliseconds(3000));
  EXPECT_TRUE(result.serving) << result.detail;
  EXPECT_EQ(result.detail, "");
}

TEST_F(ProbesTest, DrainingServerFailsWithItsStatus) {
  server_->SetServing(false);  // what SIGTERM does first
  const auto result = CheckHealth(server_->address(), "", milliseconds(3000));
  EXPECT_FALSE(result.serving);
  EXPECT_NE(result.detail.find("NOT_SERVING"), std::string::npos) << result.detail;
}

TEST_F(ProbesTest, UnknownServiceFails) {
  const auto result = CheckHealth(server_->address(), "no.such.Service", milliseconds(3000));
  EXPECT_FALSE(result.serving);
  EXPECT_NE(result.detail.find("rpc failed"), std::string::npos) << result.detail;
}

TEST(Probes, NobodyListeningFailsWithinTheDeadline) {
  const auto start = std::chrono::steady_clock::now();
  // Port 1 on loopback: nothing listens there in a test environment.
  const auto result = CheckHealth("127.0.0.1:1", "", milliseconds(300));
  EXPECT_FALSE(result.serving);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(3));
}

TEST(Probes, ResolvesNumericAddressesAndNames) {
  std::string error;
  EXPECT_EQ(ResolveAddresses("127.0.0.1", 50051, &error),
            std::vector<std::string>{"127.0.0.1:50051"});
  EXPECT_EQ(ResolveAddresses("::1", 7, &error), std::vector<std::string>{"[::1]:7"});
  const auto local = ResolveAddresses("localhost", 80, &error);
  ASSERT_FALSE(local.empty()) << error;
  for (const auto& a : local) EXPECT_TRUE(a == "127.0.0.1:80" || a == "[::1]:80") << a;
}

TEST(Probes, UnresolvableNameIsAnErrorNamingIt) {
  std::string error;
  EXPECT_TRUE(ResolveAddresses("no-such-host.invalid", 50051, &error).empty());
  EXPECT_NE(error.find("no-such-host.invalid"), std::string::npos) << error;
}

}  // namespace
