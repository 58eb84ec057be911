// The deployment probes against a real in-process env server: the health
// check the image's HEALTHCHECK runs, and the name resolution the Stats
// reader uses to reach every replica. Then the three probe binaries, run as
// processes, against TLS + token env and eval servers (and plaintext ones,
// the compose / k8s default): the right flags pass, a missing or wrong token,
// an untrusted CA and bad settings fail with a non-zero exit and the reason.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "deploy/probes/health_check.h"
#include "deploy/probes/resolve_addresses.h"
#include "rpc/server_security.h"
#include "server/env/env_server.h"
#include "server/eval/eval_service.h"
#include "server/eval/gain_policy.h"
#include "tests/hardening/test_certificates.h"

extern char** environ;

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
    const absl::Status started = server_->Start();
    ASSERT_TRUE(started.ok()) << started;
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
  const auto numeric = ResolveAddresses("127.0.0.1", 50051);
  ASSERT_TRUE(numeric.ok()) << numeric.status();
  EXPECT_EQ(*numeric, std::vector<std::string>{"127.0.0.1:50051"});
  const auto v6 = ResolveAddresses("::1", 7);
  ASSERT_TRUE(v6.ok()) << v6.status();
  EXPECT_EQ(*v6, std::vector<std::string>{"[::1]:7"});
  const auto local = ResolveAddresses("localhost", 80);
  ASSERT_TRUE(local.ok()) << local.status();
  ASSERT_FALSE(local->empty());
  for (const auto& a : *local) EXPECT_TRUE(a == "127.0.0.1:80" || a == "[::1]:80") << a;
}

TEST(Probes, UnresolvableNameIsAnErrorNamingIt) {
  const auto resolved = ResolveAddresses("no-such-host.invalid", 50051);
  ASSERT_FALSE(resolved.ok());
  // NOT_FOUND from a resolver that answers; UNAVAILABLE (EAI_AGAIN) where
  // DNS itself cannot be reached, as in a sandbox without network.
  EXPECT_TRUE(absl::IsNotFound(resolved.status()) || absl::IsUnavailable(resolved.status()))
      << resolved.status();
  EXPECT_EQ(resolved.status().message().rfind("no-such-host.invalid: ", 0), 0u)
      << resolved.status();
}

// ---------------------------------------------------------------------------
// The probe binaries over TLS and bearer tokens.

constexpr const char* kToken = "probe-token-0123456789abcdef";
constexpr const char* kWrongToken = "wrong-token-0123456789abcdef";

struct ProbeRun {
  int exit_code = -1;  // -1: did not exit by itself within the limit (killed)
  std::string out, err;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `program args...` with stdout and stderr in files under `dir`; kills
// it after 20 s so that a hanging probe fails the test instead of stalling it.
ProbeRun RunProgram(const std::string& program, const std::vector<std::string>& args,
               const std::string& dir) {
  static int counter = 0;
  const std::string base = dir + "/run" + std::to_string(++counter);
  const std::string out_path = base + ".out", err_path = base + ".err";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  std::vector<std::string> argv_strings{program};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  ProbeRun run;
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    run.err = "posix_spawn " + program + " failed: " + std::to_string(rc);
    return run;
  }
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > give_up) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      status = -1;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (status != -1 && WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  run.out = Slurp(out_path);
  run.err = Slurp(err_path);
  return run;
}

std::string Describe(const ProbeRun& run) {
  return "exit " + std::to_string(run.exit_code) + "\nstdout: " + run.out + "\nstderr: " + run.err;
}

std::string Port(const std::string& address) { return address.substr(address.rfind(':') + 1); }

// A TLS + token env server, a TLS + token eval server, a plaintext env server
// and an mTLS env server, shared by the suite (the certificates take the
// openssl tool a moment; the servers start in milliseconds).
class ProbeBinariesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<aeropilot::testing::TestCertificates> made =
        aeropilot::testing::MakeTestCertificates();
    ASSERT_TRUE(made.ok()) << made.status();
    certs_ = new aeropilot::testing::TestCertificates(*std::move(made));
    token_file_ = new std::string(certs_->dir + "/token");
    std::ofstream(*token_file_) << kToken << "\n";
    wrong_token_file_ = new std::string(certs_->dir + "/wrong-token");
    std::ofstream(*wrong_token_file_) << kWrongToken << "\n";

    aeropilot::rpc::ServerSecurityOptions tls_token;
    tls_token.tls_cert_file = certs_->server_pem;
    tls_token.tls_key_file = certs_->server_key;
    tls_token.auth_token = kToken;
    env_ = StartEnv(tls_token).release();
    plain_env_ = StartEnv({}).release();
    aeropilot::rpc::ServerSecurityOptions mtls = tls_token;
    mtls.tls_client_ca_file = certs_->ca_pem;
    mtls_env_ = StartEnv(mtls).release();

    aeropilot::eval::EvalServiceOptions options;
    options.threads_per_request = 1;
    options.baseline = aeropilot::eval::LoadBaselinePolicy(
        std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv").value();
    eval_service_ = new aeropilot::eval::EvalServiceImpl(options);
    auto credentials = aeropilot::rpc::MakeServerCredentials(tls_token, "127.0.0.1:0");
    ASSERT_TRUE(credentials.ok()) << credentials.status();
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", *credentials, &port);
    builder.RegisterService(eval_service_);
    eval_server_ = builder.BuildAndStart().release();
    ASSERT_NE(port, 0);
    eval_address_ = new std::string("127.0.0.1:" + std::to_string(port));
  }
  static void TearDownTestSuite() {
    if (eval_server_ != nullptr) eval_server_->Shutdown(std::chrono::system_clock::now());
    delete eval_server_;
    delete eval_service_;
    delete eval_address_;
    delete env_;
    delete plain_env_;
    delete mtls_env_;
    if (certs_ != nullptr) aeropilot::testing::RemoveTestCertificates(*certs_);
    delete certs_;
    delete token_file_;
    delete wrong_token_file_;
  }
  void SetUp() override {
    ASSERT_NE(env_, nullptr);
    ASSERT_NE(plain_env_, nullptr);
    ASSERT_NE(mtls_env_, nullptr);
    ASSERT_NE(eval_server_, nullptr);
  }

  static std::unique_ptr<aeropilot::env::EnvServer> StartEnv(
      const aeropilot::rpc::ServerSecurityOptions& security,
      const std::string& address = "127.0.0.1:0") {
    aeropilot::env::EnvServerConfig config;
    config.address = address;
    config.threads = 1;
    config.security = security;
    auto server = std::make_unique<aeropilot::env::EnvServer>(config);
    if (const absl::Status started = server->Start(); !started.ok()) {
      ADD_FAILURE() << started;
      return nullptr;
    }
    return server;
  }

  static ProbeRun Launch(const char* program, const std::vector<std::string>& args) {
    return RunProgram(program, args, certs_->dir);
  }
  ProbeRun HealthProbe(const std::vector<std::string>& args) { return Launch(AEROPILOT_HEALTH_PROBE, args); }
  // aeropilot-env-stats on `server`, one poll (no waiting for replicas).
  // Calls that cannot connect wait for the whole `timeout_ms`.
  ProbeRun EnvStats(const aeropilot::env::EnvServer& server, std::vector<std::string> args,
                    const std::string& timeout_ms = "3000") {
    args.insert(args.begin(), {"--host", "127.0.0.1", "--port", Port(server.address()),
                               "--wait-s", "0", "--timeout-ms", timeout_ms});
    return Launch(AEROPILOT_ENV_STATS, args);
  }
  // aeropilot-evaluate of the baseline over two starts.
  ProbeRun Evaluate(std::vector<std::string> args, const std::string& timeout_s = "5") {
    args.insert(args.begin(), {"--address", *eval_address_, "--baseline", "--count", "2",
                               "--timeout-s", timeout_s});
    return Launch(AEROPILOT_EVALUATE, args);
  }

  static aeropilot::testing::TestCertificates* certs_;
  static std::string* token_file_;
  static std::string* wrong_token_file_;
  static aeropilot::env::EnvServer* env_;        // TLS + token
  static aeropilot::env::EnvServer* plain_env_;  // plaintext, no token
  static aeropilot::env::EnvServer* mtls_env_;   // mTLS + token
  static aeropilot::eval::EvalServiceImpl* eval_service_;
  static grpc::Server* eval_server_;             // TLS + token
  static std::string* eval_address_;
};

aeropilot::testing::TestCertificates* ProbeBinariesTest::certs_ = nullptr;
std::string* ProbeBinariesTest::token_file_ = nullptr;
std::string* ProbeBinariesTest::wrong_token_file_ = nullptr;
aeropilot::env::EnvServer* ProbeBinariesTest::env_ = nullptr;
aeropilot::env::EnvServer* ProbeBinariesTest::plain_env_ = nullptr;
aeropilot::env::EnvServer* ProbeBinariesTest::mtls_env_ = nullptr;
aeropilot::eval::EvalServiceImpl* ProbeBinariesTest::eval_service_ = nullptr;
grpc::Server* ProbeBinariesTest::eval_server_ = nullptr;
std::string* ProbeBinariesTest::eval_address_ = nullptr;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// --- aeropilot-health-probe ---

TEST_F(ProbeBinariesTest, HealthProbeSpeaksTlsWithoutToken) {
  // Health is open: the CA alone is enough, and the token flags are accepted too.
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"--address", env_->address(), "--tls-ca", certs_->ca_pem},
           {"--address", env_->address(), "--tls-ca", certs_->ca_pem, "--auth-token-file",
            *token_file_, "--service", "aeropilot.v1.EnvService"},
           {"--address", "localhost:" + Port(env_->address()), "--tls-ca", certs_->ca_pem,
            "--tls-server-name", "localhost"}}) {
    const auto run = HealthProbe(args);
    EXPECT_EQ(run.exit_code, 0) << Describe(run);
    EXPECT_TRUE(Contains(run.out, "SERVING")) << Describe(run);
  }
}

TEST_F(ProbeBinariesTest, HealthProbeFailsOnUntrustedCaAndPlaintext) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"--tls-ca", certs_->rogue_ca_pem},  // server certificate not from this CA
           {}}) {                               // plaintext against TLS
    std::vector<std::string> full{"--address", env_->address(), "--timeout-ms", "500"};
    full.insert(full.end(), args.begin(), args.end());
    const auto run = HealthProbe(full);
    EXPECT_EQ(run.exit_code, 1) << Describe(run);
    EXPECT_TRUE(Contains(run.err, "not serving")) << Describe(run);
    EXPECT_TRUE(Contains(run.err, "TLS mismatch")) << Describe(run);
    EXPECT_FALSE(Contains(run.out, "SERVING")) << Describe(run);
  }
}

TEST_F(ProbeBinariesTest, HealthProbeRejectsBadSettings) {
  auto run = HealthProbe({"--address", env_->address(), "--tls-ca", "/nonexistent/ca.pem"});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "aeropilot-health-probe: --tls-ca: cannot read")) << Describe(run);
  run = HealthProbe({"--address", env_->address(), "--tls-ca", certs_->ca_pem, "--tls-cert",
                     certs_->client_pem});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "--tls-key: required with --tls-cert")) << Describe(run);
}

TEST_F(ProbeBinariesTest, HealthProbeStaysPlaintextByDefault) {
  // What the image's HEALTHCHECK runs: no security flags.
  const auto run = HealthProbe({"--address", plain_env_->address(), "--quiet"});
  EXPECT_EQ(run.exit_code, 0) << Describe(run);
  EXPECT_EQ(run.out, "");
}

// --- aeropilot-env-stats ---

TEST_F(ProbeBinariesTest, EnvStatsWithTlsAndToken) {
  for (const auto& token_flags : std::vector<std::vector<std::string>>{
           {"--auth-token-file", *token_file_}, {"--auth-token", kToken}}) {
    std::vector<std::string> args{"--tls-ca", certs_->ca_pem};
    args.insert(args.end(), token_flags.begin(), token_flags.end());
    const auto run = EnvStats(*env_, args);
    ASSERT_EQ(run.exit_code, 0) << Describe(run);
    const auto replicas = nlohmann::json::parse(run.out);
    ASSERT_EQ(replicas.size(), 1u) << run.out;
    EXPECT_EQ(replicas[0]["address"], env_->address());
    EXPECT_TRUE(replicas[0].contains("episodes_created")) << run.out;
  }
}

TEST_F(ProbeBinariesTest, EnvStatsFailsWithoutTheRightToken) {
  auto run = EnvStats(*env_, {"--tls-ca", certs_->ca_pem});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "authorization: missing")) << Describe(run);
  EXPECT_EQ(nlohmann::json::parse(run.out).size(), 0u) << run.out;

  run = EnvStats(*env_, {"--tls-ca", certs_->ca_pem, "--auth-token-file", *wrong_token_file_});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "authorization: invalid bearer token")) << Describe(run);
}

TEST_F(ProbeBinariesTest, EnvStatsFailsOnUntrustedCaAndPlaintext) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"--tls-ca", certs_->rogue_ca_pem, "--auth-token-file", *token_file_},
           {"--auth-token-file", *token_file_}}) {
    const auto run = EnvStats(*env_, args, "500");
    EXPECT_EQ(run.exit_code, 1) << Describe(run);
    EXPECT_TRUE(Contains(run.err, "Stats failed")) << Describe(run);
    EXPECT_TRUE(Contains(run.err, "TLS mismatch")) << Describe(run);
  }
}

TEST_F(ProbeBinariesTest, EnvStatsMutualTls) {
  const std::vector<std::string> base{"--tls-ca", certs_->ca_pem, "--auth-token-file", *token_file_};
  auto with_cert = base;
  with_cert.insert(with_cert.end(),
                   {"--tls-cert", certs_->client_pem, "--tls-key", certs_->client_key});
  auto run = EnvStats(*mtls_env_, with_cert);
  EXPECT_EQ(run.exit_code, 0) << Describe(run);
  run = EnvStats(*mtls_env_, base, "500");  // no client certificate
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  auto rogue = base;
  rogue.insert(rogue.end(),
               {"--tls-cert", certs_->rogue_client_pem, "--tls-key", certs_->rogue_client_key});
  run = EnvStats(*mtls_env_, rogue, "500");  // a certificate from another CA
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
}

TEST_F(ProbeBinariesTest, EnvStatsRejectsBadSettingsWithExit2) {
  auto run = EnvStats(*env_, {"--tls-ca", certs_->ca_pem, "--auth-token-file", "/nonexistent/token"});
  EXPECT_EQ(run.exit_code, 2) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "aeropilot-env-stats: --auth-token-file")) << Describe(run);
  EXPECT_EQ(run.out, "");  // no poll, no JSON
  run = EnvStats(*env_, {"--tls-ca", certs_->ca_pem, "--auth-token", "short"});
  EXPECT_EQ(run.exit_code, 2) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "--auth-token:")) << Describe(run);
}

TEST_F(ProbeBinariesTest, EnvStatsStaysPlaintextByDefault) {
  const auto run = EnvStats(*plain_env_, {});
  EXPECT_EQ(run.exit_code, 0) << Describe(run);
  EXPECT_EQ(nlohmann::json::parse(run.out).size(), 1u) << run.out;
}

// A replica still starting when the probe begins (compose brings replicas up
// together): the probe keeps polling its address and counts it once it
// answers. Its channel is kept across polls, so this also checks that a
// channel whose first connection failed recovers within --wait-s.
TEST_F(ProbeBinariesTest, EnvStatsWaitsForAReplicaThatStartsLate) {
  std::string port;
  {
    const auto reserved = StartEnv({});  // a loopback port nobody else picked
    ASSERT_NE(reserved, nullptr);
    port = Port(reserved->address());
  }  // closed: nobody listens there now
  auto probe = std::async(std::launch::async, [&] {
    return Launch(AEROPILOT_ENV_STATS, {"--host", "127.0.0.1", "--port", port, "--wait-s", "15",
                                        "--timeout-ms", "500"});
  });
  std::this_thread::sleep_for(std::chrono::seconds(2));  // a few failed polls
  const auto late = StartEnv({}, "127.0.0.1:" + port);
  ASSERT_NE(late, nullptr);
  const auto run = probe.get();
  EXPECT_EQ(run.exit_code, 0) << Describe(run);
  const auto replicas = nlohmann::json::parse(run.out);
  ASSERT_EQ(replicas.size(), 1u) << run.out;
  EXPECT_EQ(replicas[0]["address"], "127.0.0.1:" + port);
}

// --- aeropilot-evaluate ---

TEST_F(ProbeBinariesTest, EvaluateWithTlsAndToken) {
  const auto run = Evaluate({"--tls-ca", certs_->ca_pem, "--auth-token-file", *token_file_});
  ASSERT_EQ(run.exit_code, 0) << Describe(run);
  const auto summary = nlohmann::json::parse(run.out);
  EXPECT_EQ(summary["episodes"], 2) << run.out;
  EXPECT_EQ(summary["policy"], "baseline") << run.out;
}

TEST_F(ProbeBinariesTest, EvaluateFailsWithoutTokenOrOnUntrustedCa) {
  auto run = Evaluate({"--tls-ca", certs_->ca_pem});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "Evaluate failed: code 16: authorization: missing")) << Describe(run);

  run = Evaluate({"--tls-ca", certs_->ca_pem, "--auth-token-file", *wrong_token_file_});
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "invalid bearer token")) << Describe(run);

  run = Evaluate({"--tls-ca", certs_->rogue_ca_pem, "--auth-token-file", *token_file_}, "0.5");
  EXPECT_EQ(run.exit_code, 1) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "TLS mismatch")) << Describe(run);
}

TEST_F(ProbeBinariesTest, EvaluateRejectsBadSettingsWithExit2) {
  const auto run = Evaluate({"--tls-server-name", "localhost"});  // a name without TLS
  EXPECT_EQ(run.exit_code, 2) << Describe(run);
  EXPECT_TRUE(Contains(run.err, "aeropilot-evaluate: --tls-server-name")) << Describe(run);
}

}  // namespace
