// End-to-end access control: a real gRPC server on loopback with the
// credentials of server_security.h (grpc.health.v1 plus an EnvService that is
// registered nowhere, so a call past the token check answers UNIMPLEMENTED)
// and clients from client_security.h. Certificates are made at test time.
#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "rpc/client_security.h"
#include "rpc/server_security.h"
#include "tests/hardening/secure_server_fixture.h"

namespace aeropilot::rpc {
namespace {

using grpc::health::v1::Health;
using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

constexpr const char* kToken = "s3cret-token-0123456789";

class AlwaysServing : public Health::Service {
  grpc::Status Check(grpc::ServerContext*, const HealthCheckRequest*,
                     HealthCheckResponse* response) override {
    response->set_status(HealthCheckResponse::SERVING);
    return grpc::Status::OK;
  }
};

class AccessControlTest : public testing::CertificateTest {
 protected:
  void TearDown() override {
    if (server_) server_->Shutdown(std::chrono::system_clock::now());
  }

  // Starts the server on 127.0.0.1 with `options`; returns the target.
  std::string Serve(const ServerSecurityOptions& options) {
    auto credentials = MakeServerCredentials(options, "127.0.0.1:0");
    EXPECT_TRUE(credentials.ok()) << credentials.status();
    if (!credentials.ok()) return {};
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", *credentials, &port);
    builder.RegisterService(&health_);
    server_ = builder.BuildAndStart();
    EXPECT_NE(server_, nullptr);
    EXPECT_GT(port, 0);
    return "127.0.0.1:" + std::to_string(port);
  }

  static std::shared_ptr<grpc::Channel> Connect(const std::string& target,
                                                const ClientSecurityOptions& options) {
    auto channel = CreateClientChannel(target, options, grpc::ChannelArguments());
    EXPECT_TRUE(channel.ok()) << channel.status();
    return channel.ok() ? *std::move(channel) : nullptr;
  }

  static void SetDeadline(grpc::ClientContext* context) {
    context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  }

  static grpc::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel) {
    grpc::ClientContext context;
    SetDeadline(&context);
    HealthCheckRequest request;
    HealthCheckResponse response;
    return Health::NewStub(channel)->Check(&context, request, &response);
  }

  // A protected method: UNIMPLEMENTED once past the token check.
  static grpc::Status GetSpec(const std::shared_ptr<grpc::Channel>& channel) {
    grpc::ClientContext context;
    SetDeadline(&context);
    v1::GetSpecRequest request;
    v1::GetSpecResponse response;
    return v1::EnvService::NewStub(channel)->GetSpec(&context, request, &response);
  }

  AlwaysServing health_;
  std::unique_ptr<grpc::Server> server_;
};

TEST_F(AccessControlTest, PlaintextWithoutTokenServesEveryone) {
  const std::string target = Serve({});
  EXPECT_TRUE(CheckHealth(Connect(target, {})).ok());
  EXPECT_EQ(GetSpec(Connect(target, {})).error_code(), grpc::StatusCode::UNIMPLEMENTED);
}

TEST_F(AccessControlTest, TokenOnLoopbackRejectsMissingAndWrongTokens) {
  ServerSecurityOptions server;
  server.auth_token = kToken;
  const std::string target = Serve(server);

  const grpc::Status missing = GetSpec(Connect(target, {}));
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(missing.error_message().find("authorization"), std::string::npos);

  ClientSecurityOptions wrong;
  wrong.auth_token = "not-the-token-0123456789";
  EXPECT_EQ(GetSpec(Connect(target, wrong)).error_code(), grpc::StatusCode::UNAUTHENTICATED);

  ClientSecurityOptions prefix;  // same length, differs only in the last byte
  prefix.auth_token = std::string(kToken).substr(0, std::string(kToken).size() - 1) + "X";
  EXPECT_EQ(GetSpec(Connect(target, prefix)).error_code(), grpc::StatusCode::UNAUTHENTICATED);

  ClientSecurityOptions right;
  right.auth_token = kToken;
  EXPECT_EQ(GetSpec(Connect(target, right)).error_code(), grpc::StatusCode::UNIMPLEMENTED);
}

TEST_F(AccessControlTest, HealthStaysOpenForProbesByDefault) {
  ServerSecurityOptions server;
  server.auth_token = kToken;
  const std::string target = Serve(server);
  EXPECT_TRUE(CheckHealth(Connect(target, {})).ok());
}

TEST_F(AccessControlTest, HealthCanBeProtectedToo) {
  ServerSecurityOptions server;
  server.auth_token = kToken;
  server.open_methods.clear();
  const std::string target = Serve(server);
  EXPECT_EQ(CheckHealth(Connect(target, {})).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  ClientSecurityOptions right;
  right.auth_token = kToken;
  EXPECT_TRUE(CheckHealth(Connect(target, right)).ok());
}

TEST_F(AccessControlTest, ManualMetadataWithLowercaseSchemeIsAccepted) {
  ServerSecurityOptions server;
  server.auth_token = kToken;
  server.open_methods.clear();
  const std::string target = Serve(server);
  grpc::ClientContext context;
  SetDeadline(&context);
  context.AddMetadata("authorization", std::string("bearer ") + kToken);
  HealthCheckRequest request;
  HealthCheckResponse response;
  EXPECT_TRUE(Health::NewStub(Connect(target, {}))->Check(&context, request, &response).ok());
}

TEST_F(AccessControlTest, TlsServesTlsClientsThatTrustTheCa) {
  const std::string target = Serve(TlsServer());
  EXPECT_TRUE(CheckHealth(Connect(target, TlsClient())).ok());
  ClientSecurityOptions by_name = TlsClient();
  by_name.tls_server_name = "localhost";
  EXPECT_TRUE(CheckHealth(Connect(target, by_name)).ok());
}

TEST_F(AccessControlTest, PlaintextClientCannotTalkToTlsServer) {
  const std::string target = Serve(TlsServer());
  const grpc::Status status = CheckHealth(Connect(target, {}));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
}

TEST_F(AccessControlTest, TlsClientRejectsServerFromAnotherCa) {
  const std::string target = Serve(TlsServer());
  ClientSecurityOptions client;
  client.tls_ca_file = certs_->rogue_ca_pem;
  EXPECT_EQ(CheckHealth(Connect(target, client)).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(AccessControlTest, TlsClientRejectsWrongServerName) {
  const std::string target = Serve(TlsServer());
  ClientSecurityOptions client = TlsClient();
  client.tls_server_name = "elsewhere.example";
  EXPECT_EQ(CheckHealth(Connect(target, client)).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(AccessControlTest, MutualTlsRequiresAClientCertificateFromTheCa) {
  ServerSecurityOptions server = TlsServer();
  server.tls_client_ca_file = certs_->ca_pem;
  const std::string target = Serve(server);

  EXPECT_EQ(CheckHealth(Connect(target, TlsClient())).error_code(),
            grpc::StatusCode::UNAVAILABLE);

  ClientSecurityOptions impostor = TlsClient();
  impostor.tls_cert_file = certs_->rogue_client_pem;
  impostor.tls_key_file = certs_->rogue_client_key;
  EXPECT_EQ(CheckHealth(Connect(target, impostor)).error_code(), grpc::StatusCode::UNAVAILABLE);

  ClientSecurityOptions member = TlsClient();
  member.tls_cert_file = certs_->client_pem;
  member.tls_key_file = certs_->client_key;
  EXPECT_TRUE(CheckHealth(Connect(target, member)).ok());
}

TEST_F(AccessControlTest, TlsWithTokenNeedsBoth) {
  ServerSecurityOptions server = TlsServer();
  server.auth_token = kToken;
  const std::string target = Serve(server);
  EXPECT_EQ(GetSpec(Connect(target, TlsClient())).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  ClientSecurityOptions client = TlsClient();
  client.auth_token = kToken;
  EXPECT_EQ(GetSpec(Connect(target, client)).error_code(), grpc::StatusCode::UNIMPLEMENTED);
  ClientSecurityOptions plaintext;
  plaintext.auth_token = kToken;
  EXPECT_EQ(GetSpec(Connect(target, plaintext)).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(AccessControlTest, TokenWithoutTlsIsRefusedOffLoopback) {
  ServerSecurityOptions server;
  server.auth_token = kToken;
  const auto refused = MakeServerCredentials(server, "0.0.0.0:50051");
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument) << refused.status();
  EXPECT_EQ(refused.status().message().rfind("--auth-token: a token without TLS", 0), 0u)
      << refused.status();
  ServerSecurityOptions tls = TlsServer();
  tls.auth_token = kToken;
  const auto accepted = MakeServerCredentials(tls, "0.0.0.0:50051");
  ASSERT_TRUE(accepted.ok()) << accepted.status();
  EXPECT_NE(*accepted, nullptr);
}

}  // namespace
}  // namespace aeropilot::rpc
