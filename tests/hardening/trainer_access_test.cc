// The trainer's env connection (EnvSession) through access control: with the
// token and TLS settings it trains against a protected env server; without
// them its first call fails with the reason, not silently.
#include <chrono>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "server/env/env_server.h"
#include "tests/hardening/secure_server_fixture.h"
#include "trainer/env_session.h"

namespace aeropilot::trainer {
namespace {

constexpr const char* kToken = "trainer-token-0123456789abcdef";

class TrainerAccessTest : public testing::CertificateTest {
 protected:
  void SetUp() override {
    env::EnvServerConfig config;
    config.address = "127.0.0.1:0";
    config.threads = 1;
    config.security = TlsServer();
    config.security.auth_token = kToken;
    server_ = std::make_unique<env::EnvServer>(config);
    const absl::Status started = server_->Start();
    ASSERT_TRUE(started.ok()) << started;
  }

  // One Reset over a fresh session; false with the session's error.
  bool ResetOne(const rpc::ClientSecurityOptions& security, std::string* error) {
    EnvSession session(server_->address(), security);
    if (absl::Status s = session.Open(std::chrono::seconds(3)); !s.ok()) {
      *error = std::string(s.message());
      return false;
    }
    v1::SessionRequest request;
    request.mutable_reset()->add_episodes();
    v1::SessionResponse response;
    const absl::Status s = session.Call(&request, &response);
    *error = std::string(s.message());
    return s.ok() && response.reset().episodes_size() == 1;
  }

  std::unique_ptr<env::EnvServer> server_;
};

TEST_F(TrainerAccessTest, TlsAndTokenReachTheServer) {
  rpc::ClientSecurityOptions security = TlsClient();
  security.auth_token = kToken;
  std::string error;
  EXPECT_TRUE(ResetOne(security, &error)) << error;
}

TEST_F(TrainerAccessTest, MissingTokenFailsWithUnauthenticated) {
  rpc::ClientSecurityOptions security = TlsClient();
  std::string error;
  EXPECT_FALSE(ResetOne(security, &error));
  EXPECT_NE(error.find("authorization"), std::string::npos) << "[" << error << "]";
  EXPECT_EQ(server_->core().live_episodes(), 0u);
}

TEST_F(TrainerAccessTest, PlaintextTrainerCannotConnectToTlsServer) {
  rpc::ClientSecurityOptions security;
  security.auth_token = kToken;
  std::string error;
  EXPECT_FALSE(ResetOne(security, &error));
  EXPECT_FALSE(error.empty());
}

TEST_F(TrainerAccessTest, BadSettingsAreReportedByOpen) {
  rpc::ClientSecurityOptions security;
  security.tls_ca_file = "/nonexistent/ca.pem";
  EnvSession session(server_->address(), security);
  const absl::Status s = session.Open(std::chrono::seconds(1));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().rfind("--tls-ca: cannot read", 0), 0u) << s;
}

}  // namespace
}  // namespace aeropilot::trainer
