// Access control wired into the real environment server (EnvServer, as
// aeropilot-env-server runs it): the token guards every EnvService RPC and the
// Session stream, health stays open for probes, TLS refuses plaintext
// clients, and a token without TLS off loopback is refused at start.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "rpc/client_security.h"
#include "server/env/env_server.h"
#include "tests/hardening/secure_server_fixture.h"

namespace aeropilot::env {
namespace {

constexpr const char* kToken = "env-server-token-0123456789abcdef";

class EnvServerAccessTest : public testing::CertificateTest {
 protected:

  void Start(const rpc::ServerSecurityOptions& security) {
    EnvServerConfig config;
    config.address = "127.0.0.1:0";
    config.threads = 1;
    config.security = security;
    server_ = std::make_unique<EnvServer>(config);
    const absl::Status started = server_->Start();
    ASSERT_TRUE(started.ok()) << started;
  }

  std::unique_ptr<v1::EnvService::Stub> Stub(const rpc::ClientSecurityOptions& security) {
    auto channel = rpc::CreateClientChannel(server_->address(), security, grpc::ChannelArguments());
    EXPECT_TRUE(channel.ok()) << channel.status();
    if (!channel.ok()) return nullptr;
    channels_.push_back(*channel);
    return v1::EnvService::NewStub(*channel);
  }

  static void SetDeadline(grpc::ClientContext* context) {
    context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  }

  grpc::Status GetSpec(const rpc::ClientSecurityOptions& security) {
    grpc::ClientContext context;
    SetDeadline(&context);
    v1::GetSpecRequest request;
    v1::GetSpecResponse response;
    return Stub(security)->GetSpec(&context, request, &response);
  }

  std::unique_ptr<EnvServer> server_;
  std::vector<std::shared_ptr<grpc::Channel>> channels_;
};

rpc::ClientSecurityOptions WithToken(const char* token) {
  rpc::ClientSecurityOptions options;
  options.auth_token = token;
  return options;
}

TEST_F(EnvServerAccessTest, TokenGuardsUnaryRpcs) {
  rpc::ServerSecurityOptions security;
  security.auth_token = kToken;
  Start(security);
  EXPECT_EQ(GetSpec({}).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(GetSpec(WithToken("wrong-token-0123456789abcdefghijk")).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(GetSpec(WithToken(kToken)).ok());

  // A rejected Reset creates nothing.
  grpc::ClientContext context;
  SetDeadline(&context);
  v1::ResetRequest reset;
  reset.add_episodes();
  v1::ResetResponse response;
  EXPECT_EQ(Stub({})->Reset(&context, reset, &response).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(server_->core().live_episodes(), 0u);
}

TEST_F(EnvServerAccessTest, TokenGuardsTheSessionStream) {
  rpc::ServerSecurityOptions security;
  security.auth_token = kToken;
  Start(security);
  for (const bool with_token : {false, true}) {
    auto stub = Stub(with_token ? WithToken(kToken) : rpc::ClientSecurityOptions{});
    grpc::ClientContext context;
    SetDeadline(&context);
    auto stream = stub->Session(&context);
    v1::SessionRequest request;
    request.set_request_id(1);
    request.mutable_reset()->add_episodes();
    stream->Write(request);
    v1::SessionResponse response;
    const bool answered = stream->Read(&response);
    stream->WritesDone();
    const grpc::Status status = stream->Finish();
    if (with_token) {
      EXPECT_TRUE(answered);
      EXPECT_EQ(response.reset().episodes_size(), 1);
      EXPECT_TRUE(status.ok()) << status.error_message();
    } else {
      EXPECT_FALSE(answered);
      EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED);
    }
  }
}

TEST_F(EnvServerAccessTest, HealthAnswersProbesWithoutToken) {
  rpc::ServerSecurityOptions security;
  security.auth_token = kToken;
  Start(security);
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  grpc::ClientContext context;
  SetDeadline(&context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service("aeropilot.v1.EnvService");
  grpc::health::v1::HealthCheckResponse response;
  ASSERT_TRUE(grpc::health::v1::Health::NewStub(channel)->Check(&context, request, &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(EnvServerAccessTest, MutualTlsServer) {
  rpc::ServerSecurityOptions security = TlsServer();
  security.tls_client_ca_file = certs_->ca_pem;
  Start(security);
  EXPECT_EQ(GetSpec({}).error_code(), grpc::StatusCode::UNAVAILABLE);
  rpc::ClientSecurityOptions no_cert = TlsClient();
  EXPECT_EQ(GetSpec(no_cert).error_code(), grpc::StatusCode::UNAVAILABLE);
  rpc::ClientSecurityOptions member = no_cert;
  member.tls_cert_file = certs_->client_pem;
  member.tls_key_file = certs_->client_key;
  EXPECT_TRUE(GetSpec(member).ok());
}

TEST_F(EnvServerAccessTest, StartRefusesBadSecuritySettings) {
  EnvServerConfig config;
  config.address = "0.0.0.0:0";
  config.security.auth_token = kToken;
  EnvServer server(config);
  const absl::Status refused = server.Start();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument) << refused;
  EXPECT_EQ(std::string(refused.message()).rfind("--auth-token: a token without TLS", 0), 0u)
      << refused;

  EnvServerConfig half;
  half.address = "127.0.0.1:0";
  half.security.tls_cert_file = certs_->server_pem;
  EnvServer half_server(half);
  const absl::Status half_refused = half_server.Start();
  EXPECT_EQ(half_refused, absl::InvalidArgumentError("--tls-key: required with --tls-cert"));

  EnvServerConfig missing;
  missing.address = "127.0.0.1:0";
  missing.security.tls_cert_file = certs_->server_pem;
  missing.security.tls_key_file = certs_->dir + "/no-such.key";
  EnvServer missing_server(missing);
  const absl::Status missing_refused = missing_server.Start();
  EXPECT_EQ(missing_refused.code(), absl::StatusCode::kNotFound) << missing_refused;
  EXPECT_EQ(missing_refused.message().rfind("--tls-key: cannot read '" + certs_->dir, 0), 0u)
      << missing_refused;
}

}  // namespace
}  // namespace aeropilot::env
