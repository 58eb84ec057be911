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

#include "rpc/bearer_token.h"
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

bool StartsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

TEST(BearerToken, FileTokenIsTrimmed) {
  TempFile file("  abcdefghijklmnop-123\n\n");
  std::string token, error;
  ASSERT_TRUE(LoadBearerToken("", file.path(), &token, &error)) << error;
  EXPECT_EQ(token, "abcdefghijklmnop-123");
}

TEST(BearerToken, NoSourceMeansNoAuthentication) {
  std::string token = "stale", error;
  ASSERT_TRUE(LoadBearerToken("", "", &token, &error));
  EXPECT_TRUE(token.empty());
}

TEST(BearerToken, BothSourcesIsAnError) {
  TempFile file("abcdefghijklmnop");
  std::string token, error;
  EXPECT_FALSE(LoadBearerToken("abcdefghijklmnop", file.path(), &token, &error));
  EXPECT_TRUE(StartsWith(error, "--auth-token-file:")) << error;
}

TEST(BearerToken, ShortOrSpacedTokensAreRejectedNamingTheFlag) {
  std::string token, error;
  EXPECT_FALSE(LoadBearerToken("short", "", &token, &error));
  EXPECT_TRUE(StartsWith(error, "--auth-token: the token must be 16")) << error;
  EXPECT_FALSE(LoadBearerToken("has a space in the middle", "", &token, &error));
  EXPECT_TRUE(StartsWith(error, "--auth-token: character 3")) << error;
  TempFile control("abcdefgh\x01ijklmnopq");
  EXPECT_FALSE(LoadBearerToken("", control.path(), &token, &error));
  EXPECT_TRUE(StartsWith(error, "--auth-token-file: character 8")) << error;
  EXPECT_FALSE(LoadBearerToken(std::string(5000, 'a'), "", &token, &error));
}

TEST(BearerToken, MissingFileNamesFlagAndPath) {
  std::string token, error;
  EXPECT_FALSE(LoadBearerToken("", "/nonexistent/aeropilot-token", &token, &error));
  EXPECT_TRUE(StartsWith(error, "--auth-token-file: cannot read '/nonexistent/aeropilot-token'"))
      << error;
}

TEST(BearerToken, ConstantTimeEqualsIsEquality) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
}

TEST(ServerSecurity, HalfAKeyPairIsAnError) {
  std::string error;
  ServerSecurityOptions cert_only;
  cert_only.tls_cert_file = "/tmp/x.pem";
  EXPECT_EQ(MakeServerCredentials(cert_only, "127.0.0.1:0", &error), nullptr);
  EXPECT_EQ(error, "--tls-key: required with --tls-cert");
  ServerSecurityOptions key_only;
  key_only.tls_key_file = "/tmp/x.key";
  EXPECT_EQ(MakeServerCredentials(key_only, "127.0.0.1:0", &error), nullptr);
  EXPECT_EQ(error, "--tls-cert: required with --tls-key");
}

TEST(ServerSecurity, ClientCaNeedsTls) {
  ServerSecurityOptions options;
  options.tls_client_ca_file = "/tmp/ca.pem";
  std::string error;
  EXPECT_EQ(MakeServerCredentials(options, "127.0.0.1:0", &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--tls-client-ca:")) << error;
}

TEST(ServerSecurity, NonPemAndMissingFilesNameTheFlag) {
  TempFile garbage("this is not a certificate");
  ServerSecurityOptions options;
  options.tls_cert_file = garbage.path();
  options.tls_key_file = garbage.path();
  std::string error;
  EXPECT_EQ(MakeServerCredentials(options, "127.0.0.1:0", &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--tls-key: '" + garbage.path() + "' is not PEM")) << error;
  options.tls_key_file = "/nonexistent/key.pem";
  EXPECT_EQ(MakeServerCredentials(options, "127.0.0.1:0", &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--tls-key: cannot read")) << error;
}

TEST(ServerSecurity, PlaintextWithoutTokenIsInsecureCredentials) {
  std::string error;
  EXPECT_NE(MakeServerCredentials({}, "0.0.0.0:50051", &error), nullptr) << error;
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
  std::string error;
  ClientSecurityOptions half;
  half.tls_cert_file = "/tmp/c.pem";
  EXPECT_EQ(CreateClientChannel("127.0.0.1:1", half, {}, &error), nullptr);
  EXPECT_EQ(error, "--tls-key: required with --tls-cert");

  ClientSecurityOptions name_only;
  name_only.tls_server_name = "localhost";
  EXPECT_EQ(CreateClientChannel("127.0.0.1:1", name_only, {}, &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--tls-server-name:")) << error;

  ClientSecurityOptions missing_ca;
  missing_ca.tls_ca_file = "/nonexistent/ca.pem";
  EXPECT_EQ(CreateClientChannel("127.0.0.1:1", missing_ca, {}, &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--tls-ca: cannot read")) << error;

  ClientSecurityOptions bad_token;
  bad_token.auth_token = "x";
  EXPECT_EQ(CreateClientChannel("127.0.0.1:1", bad_token, {}, &error), nullptr);
  EXPECT_TRUE(StartsWith(error, "--auth-token:")) << error;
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
