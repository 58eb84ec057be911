// The settings side of access control: token sources and shapes, the rules
// between the TLS flags, loopback detection and the CLI flag names. Every
// error must name the flag at fault.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "rpc/bearer_token.h"
#include "rpc/read_text_file.h"
#include "rpc/client_security.h"
#include "rpc/security_flags.h"
#include "rpc/server_security.h"

namespace aeropilot::rpc {
namespace {

class TempFile {
 public:
  explicit TempFile(const std::string& contents)
      : path_((std::filesystem::temp_directory_path() /
               ("aeropilot-sec-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "-" + std::to_string(counter_++)))
                  .string()) {
    std::ofstream(path_) << contents;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

// `status` failed with `code` and a message starting with `prefix` (the flag).
::testing::AssertionResult FailsWith(const absl::Status& status, absl::StatusCode code,
                                     const std::string& prefix) {
  if (status.code() == code && status.message().rfind(prefix, 0) == 0) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "expected " << absl::StatusCodeToString(code) << " \""
                                       << prefix << "...\", got " << status;
}

TEST(BearerToken, FileTokenIsTrimmed) {
  TempFile file("  abcdefghijklmnop-123\n\n");
  const absl::StatusOr<std::string> token = LoadBearerToken("", file.path());
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_EQ(*token, "abcdefghijklmnop-123");
}

TEST(BearerToken, NoSourceMeansNoAuthentication) {
  const absl::StatusOr<std::string> token = LoadBearerToken("", "");
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_TRUE(token->empty());
}

TEST(BearerToken, BothSourcesIsAnError) {
  TempFile file("abcdefghijklmnop");
  EXPECT_TRUE(FailsWith(LoadBearerToken("abcdefghijklmnop", file.path()).status(),
                        absl::StatusCode::kInvalidArgument,
                        "--auth-token-file: give either --auth-token or --auth-token-file"));
}

TEST(BearerToken, ShortOrSpacedTokensAreRejectedNamingTheFlag) {
  const absl::StatusCode invalid = absl::StatusCode::kInvalidArgument;
  EXPECT_TRUE(FailsWith(LoadBearerToken("short", "").status(), invalid,
                        "--auth-token: the token must be 16 to 4096 characters long, not 5"));
  EXPECT_TRUE(FailsWith(LoadBearerToken("has a space in the middle", "").status(), invalid,
                        "--auth-token: character 3 of the token is not visible ASCII"));
  TempFile control("abcdefgh\x01ijklmnopq");
  EXPECT_TRUE(FailsWith(LoadBearerToken("", control.path()).status(), invalid,
                        "--auth-token-file: character 8"));
  EXPECT_TRUE(FailsWith(LoadBearerToken(std::string(5000, 'a'), "").status(), invalid,
                        "--auth-token: the token must be 16 to 4096 characters long, not 5000"));
}

TEST(BearerToken, ShapeCheckSaysWhyWithoutTheFlag) {
  EXPECT_TRUE(CheckBearerTokenShape("abcdefghijklmnop").ok());
  EXPECT_TRUE(FailsWith(CheckBearerTokenShape("abc"), absl::StatusCode::kInvalidArgument,
                        "the token must be 16"));
  EXPECT_TRUE(FailsWith(CheckBearerTokenShape("abcdefghijklmno\x7f"),
                        absl::StatusCode::kInvalidArgument, "character 15 of the token"));
}

TEST(BearerToken, MissingFileNamesFlagAndPath) {
  EXPECT_TRUE(FailsWith(LoadBearerToken("", "/nonexistent/aeropilot-token").status(),
                        absl::StatusCode::kNotFound,
                        "--auth-token-file: cannot read '/nonexistent/aeropilot-token': "));
}

TEST(ReadTextFile, ReturnsTheContentsOrAnErrorNamingTheField) {
  TempFile file("line one\nline two\n");
  const absl::StatusOr<std::string> contents = ReadTextFile(file.path(), "--tls-ca");
  ASSERT_TRUE(contents.ok()) << contents.status();
  EXPECT_EQ(*contents, "line one\nline two\n");
  EXPECT_TRUE(FailsWith(ReadTextFile("/nonexistent/ca.pem", "--tls-ca").status(),
                        absl::StatusCode::kNotFound,
                        "--tls-ca: cannot read '/nonexistent/ca.pem': No such file or directory"));
}

TEST(BearerToken, ConstantTimeEqualsIsEquality) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
}

TEST(ServerSecurity, HalfAKeyPairIsAnError) {
  ServerSecurityOptions cert_only;
  cert_only.tls_cert_file = "/tmp/x.pem";
  const auto cert_only_credentials = MakeServerCredentials(cert_only, "127.0.0.1:0");
  EXPECT_EQ(cert_only_credentials.status(),
            absl::InvalidArgumentError("--tls-key: required with --tls-cert"));
  ServerSecurityOptions key_only;
  key_only.tls_key_file = "/tmp/x.key";
  const auto key_only_credentials = MakeServerCredentials(key_only, "127.0.0.1:0");
  EXPECT_EQ(key_only_credentials.status(),
            absl::InvalidArgumentError("--tls-cert: required with --tls-key"));
}

TEST(ServerSecurity, ClientCaNeedsTls) {
  ServerSecurityOptions options;
  options.tls_client_ca_file = "/tmp/ca.pem";
  EXPECT_TRUE(FailsWith(MakeServerCredentials(options, "127.0.0.1:0").status(),
                        absl::StatusCode::kInvalidArgument, "--tls-client-ca: needs --tls-cert"));
}

TEST(ServerSecurity, NonPemAndMissingFilesNameTheFlag) {
  TempFile garbage("this is not a certificate");
  ServerSecurityOptions options;
  options.tls_cert_file = garbage.path();
  options.tls_key_file = garbage.path();
  EXPECT_TRUE(FailsWith(MakeServerCredentials(options, "127.0.0.1:0").status(),
                        absl::StatusCode::kInvalidArgument,
                        "--tls-key: '" + garbage.path() + "' is not PEM (no '-----BEGIN' line)"));
  options.tls_key_file = "/nonexistent/key.pem";
  EXPECT_TRUE(FailsWith(MakeServerCredentials(options, "127.0.0.1:0").status(),
                        absl::StatusCode::kNotFound,
                        "--tls-key: cannot read '/nonexistent/key.pem': "));
}

TEST(ServerSecurity, TokenWithoutTlsOffLoopbackIsRefused) {
  ServerSecurityOptions options;
  options.auth_token = "abcdefghijklmnopqrstu";
  EXPECT_TRUE(FailsWith(MakeServerCredentials(options, "0.0.0.0:50051").status(),
                        absl::StatusCode::kInvalidArgument,
                        "--auth-token: a token without TLS would cross the network"));
  const auto local = MakeServerCredentials(options, "127.0.0.1:0");
  ASSERT_TRUE(local.ok()) << local.status();
  EXPECT_NE(*local, nullptr);
}

TEST(ServerSecurity, PlaintextWithoutTokenBeyondLoopbackNeedsInsecurePublic) {
  for (const char* address : {"0.0.0.0:50051", "[::]:50051", "10.1.2.3:7"}) {
    EXPECT_TRUE(FailsWith(MakeServerCredentials({}, address).status(),
                          absl::StatusCode::kInvalidArgument,
                          std::string("--address: '") + address +
                              "' is reachable from other hosts, and without TLS or a token"))
        << address;
  }
  ServerSecurityOptions open;
  open.insecure_public = true;
  const auto credentials = MakeServerCredentials(open, "0.0.0.0:50051");
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  EXPECT_NE(*credentials, nullptr);
  EXPECT_EQ(ExposureWarning(open, "0.0.0.0:50051").rfind("INSECURE: 0.0.0.0:50051 is plaintext", 0),
            0u);
  const auto local = MakeServerCredentials({}, "127.0.0.1:0");
  ASSERT_TRUE(local.ok()) << local.status();
  EXPECT_EQ(ExposureWarning({}, "127.0.0.1:0"), "");
}

TEST(ServerSecurity, TlsWithoutTokenBeyondLoopbackIsWarnedAbout) {
  ServerSecurityOptions tls;
  tls.tls_cert_file = "c";
  tls.tls_key_file = "k";
  EXPECT_EQ(ExposureWarning(tls, "[::]:1").rfind("EXPOSED: [::]:1 has TLS but neither", 0), 0u);
  tls.auth_token = "abcdefghijklmnopqrstu";
  EXPECT_EQ(ExposureWarning(tls, "[::]:1"), "");
}

TEST(ServerSecurity, DescriptionNeverContainsTheSecret) {
  ServerSecurityOptions options;
  options.auth_token = "abcdefghijklmnopqrstu";
  options.tls_cert_file = "c";
  options.tls_client_ca_file = "ca";
  const std::string text = DescribeServerSecurity(options);
  EXPECT_EQ(text.find(options.auth_token), std::string::npos);
  EXPECT_NE(text.find("mTLS"), std::string::npos);
  EXPECT_NE(text.find("token"), std::string::npos);
  EXPECT_EQ(DescribeServerSecurity({}), "plaintext");
}

TEST(LoopbackAddress, RecognisesLoopbackForms) {
  for (const char* address : {"127.0.0.1:50051", "127.1.2.3:0", "localhost:1", "[::1]:50051",
                              "::1", "unix:/tmp/env.sock", "unix-abstract:env"}) {
    EXPECT_TRUE(IsLoopbackAddress(address)) << address;
  }
  for (const char* address : {"0.0.0.0:50051", "[::]:50051", "10.0.0.1:1", "example.org:443",
                              "128.0.0.1:1", "[::2]:1", ""}) {
    EXPECT_FALSE(IsLoopbackAddress(address)) << address;
  }
}

TEST(ClientSecurity, SettingErrorsNameTheFlag) {
  const absl::StatusCode invalid = absl::StatusCode::kInvalidArgument;
  ClientSecurityOptions half;
  half.tls_cert_file = "/tmp/c.pem";
  EXPECT_EQ(CreateClientChannel("127.0.0.1:1", half, {}).status(),
            absl::InvalidArgumentError("--tls-key: required with --tls-cert"));

  ClientSecurityOptions name_only;
  name_only.tls_server_name = "localhost";
  EXPECT_TRUE(FailsWith(CreateClientChannel("127.0.0.1:1", name_only, {}).status(), invalid,
                        "--tls-server-name: only meaningful with TLS"));

  ClientSecurityOptions missing_ca;
  missing_ca.tls_ca_file = "/nonexistent/ca.pem";
  EXPECT_TRUE(FailsWith(CreateClientChannel("127.0.0.1:1", missing_ca, {}).status(),
                        absl::StatusCode::kNotFound,
                        "--tls-ca: cannot read '/nonexistent/ca.pem': "));

  ClientSecurityOptions bad_token;
  bad_token.auth_token = "x";
  EXPECT_TRUE(FailsWith(CreateClientChannel("127.0.0.1:1", bad_token, {}).status(), invalid,
                        "--auth-token: the token must be 16"));
}

TEST(ClientSecurity, GoodSettingsGiveAChannel) {
  ClientSecurityOptions token_only;
  token_only.auth_token = "abcdefghijklmnopqrstu";
  const auto channel = CreateClientChannel("127.0.0.1:1", token_only, {});
  ASSERT_TRUE(channel.ok()) << channel.status();
  EXPECT_NE(*channel, nullptr);
}

TEST(SecurityFlags, ServerFlagsFillTheOptions) {
  CLI::App app;
  ServerSecurityOptions options;
  AddServerSecurityFlags(app, &options);
  std::vector<std::string> args = {"--auth-token-file", "/t", "--tls-client-ca", "/ca",
                                   "--tls-key",         "/k", "--tls-cert",      "/c"};
  std::reverse(args.begin(), args.end());  // CLI11 parses a reversed vector
  app.parse(args);
  EXPECT_EQ(options.tls_cert_file, "/c");
  EXPECT_EQ(options.tls_key_file, "/k");
  EXPECT_EQ(options.tls_client_ca_file, "/ca");
  EXPECT_EQ(options.auth_token_file, "/t");
  EXPECT_TRUE(options.auth_token.empty());
}

TEST(SecurityFlags, ClientFlagsTakeAPrefix) {
  CLI::App app;
  ClientSecurityOptions env, eval;
  AddClientSecurityFlags(app, &env);
  AddClientSecurityFlags(app, &eval, "eval-");
  std::vector<std::string> args = {"--tls", "--auth-token", "abc", "--eval-tls-ca", "/ca",
                                   "--eval-tls-server-name", "eval.lab"};
  std::reverse(args.begin(), args.end());
  app.parse(args);
  EXPECT_TRUE(env.tls);
  EXPECT_EQ(env.auth_token, "abc");
  EXPECT_TRUE(env.tls_ca_file.empty());
  EXPECT_FALSE(eval.tls);
  EXPECT_TRUE(eval.uses_tls());
  EXPECT_EQ(eval.tls_ca_file, "/ca");
  EXPECT_EQ(eval.tls_server_name, "eval.lab");
}

}  // namespace
}  // namespace aeropilot::rpc
