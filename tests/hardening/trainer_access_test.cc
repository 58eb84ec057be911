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

  // One Reset over a fresh session: the session's error, or INTERNAL if the
  // reply does not hold the one episode asked for.
  absl::Status ResetOne(const rpc::ClientSecurityOptions& security) {
    EnvSession session(server_->address(), security);
    if (absl::Status s = session.Open(std::chrono::seconds(3)); !s.ok()) return s;
    v1::SessionRequest request;
    request.mutable_reset()->add_episodes();
    v1::SessionResponse response;
    if (absl::Status s = session.Call(&request, &response); !s.ok()) return s;
    if (response.reset().episodes_size() != 1) {
      return absl::InternalError("Reset answered " +
                                 std::to_string(response.reset().episodes_size()) + " episodes");
    }
    return absl::OkStatus();
  }

  std::unique_ptr<env::EnvServer> server_;
};

TEST_F(TrainerAccessTest, TlsAndTokenReachTheServer) {
  rpc::ClientSecurityOptions security = TlsClient();
  security.auth_token = kToken;
  const absl::Status reset = ResetOne(security);
  EXPECT_TRUE(reset.ok()) << reset;
}

TEST_F(TrainerAccessTest, MissingTokenFailsWithUnauthenticated) {
  rpc::ClientSecurityOptions security = TlsClient();
  const absl::Status reset = ResetOne(security);
  // The server ends the stream with UNAUTHENTICATED; EnvSession reports a
  // stream the server closed as UNAVAILABLE, quoting the server's reason.
  EXPECT_EQ(reset.code(), absl::StatusCode::kUnavailable) << reset;
  EXPECT_NE(reset.message().find("authorization: missing"), std::string::npos) << reset;
  EXPECT_EQ(server_->core().live_episodes(), 0u);
}

TEST_F(TrainerAccessTest, PlaintextTrainerCannotConnectToTlsServer) {
  rpc::ClientSecurityOptions security;
  security.auth_token = kToken;
  const absl::Status reset = ResetOne(security);
  EXPECT_EQ(reset.code(), absl::StatusCode::kUnavailable) << reset;
  EXPECT_FALSE(reset.message().empty());
}

TEST_F(TrainerAccessTest, BadSettingsAreReportedByOpen) {
  rpc::ClientSecurityOptions security;
  security.tls_ca_file = "/nonexistent/ca.pem";
  EnvSession session(server_->address(), security);
  const absl::Status s = session.Open(std::chrono::seconds(1));
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_EQ(s.message().rfind("--tls-ca: cannot read '/nonexistent/ca.pem': ", 0), 0u) << s;

  rpc::ClientSecurityOptions half;
  half.tls_cert_file = "/tmp/c.pem";
  EnvSession half_session(server_->address(), half);
  EXPECT_EQ(half_session.Open(std::chrono::seconds(1)),
            absl::InvalidArgumentError("--tls-key: required with --tls-cert"));
}

}  // namespace
}  // namespace aeropilot::trainer
