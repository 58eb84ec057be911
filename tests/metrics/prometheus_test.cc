// Against a real Prometheus (Debian's `prometheus`, installed by
// tools/install_deps.sh --test): it scrapes an aeropilot-env-server's
// /metrics every second while a client steps episodes, and its HTTP query
// API (/api/v1/query) must show the target up and aeropilot_env_steps_total
// rising between two of its samples. The repository's alerting rules and
// scrape configuration (deploy/prometheus/) must pass `promtool check`.
// Each test skips, saying so, only when its binary is not installed.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aeropilot/v1/env.grpc.pb.h"
#include "tests/env/env_test_util.h"
#include "tests/env/server_process.h"
#include "tests/metrics/http_get.h"

extern char** environ;

namespace aeropilot::testing {
namespace {

namespace fs = std::filesystem;

// `name` on PATH (and Debian's /usr/bin), or "".
std::string FindProgram(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/bin:/usr/sbin";
  size_t start = 0;
  while (start <= path.size()) {
    const size_t end = std::min(path.find(':', start), path.size());
    const fs::path candidate = fs::path(path.substr(start, end - start)) / name;
    if (end > start && access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return "";
}

// A child process with stdout and stderr in `log`; killed (SIGTERM, then
// waited for) when destroyed.
class Child {
 public:
  Child(const std::string& program, std::vector<std::string> args, const std::string& log) {
    args.insert(args.begin(), program);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    EXPECT_EQ(posix_spawn(&pid_, program.c_str(), &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool Running() const { return pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }

 private:
  pid_t pid_ = -1;
};

// Runs `command` to its end; its exit status, output into `out`.
int RunCommand(const std::string& command, std::string* out) {
  FILE* f = popen((command + " 2>&1").c_str(), "r");
  if (!f) return -1;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, f)) > 0;) out->append(buf, n);
  const int status = pclose(f);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// The value of a one-sample instant vector `query` (nullopt: no sample yet).
std::optional<double> Query(const std::string& prometheus, const std::string& query) {
  absl::StatusOr<HttpResponse> r = HttpGet(prometheus, "/api/v1/query?query=" + UrlEncode(query));
  if (!r.ok() || r->status != 200) return std::nullopt;
  const nlohmann::json j = nlohmann::json::parse(r->body);
  EXPECT_EQ(j.at("status"), "success") << r->body;
  const auto& result = j.at("data").at("result");
  if (j.at("data").at("resultType") != "vector" || result.size() != 1) return std::nullopt;
  return std::stod(result[0].at("value")[1].get<std::string>());
}

TEST(Prometheus, ScrapesAnEnvServerAndSeesItsStepsCounterRise) {
  const std::string prometheus_bin = FindProgram("prometheus");
  if (prometheus_bin.empty()) {
    GTEST_SKIP() << "prometheus is not installed (tools/install_deps.sh --test installs Debian's)";
  }
  ServerProcess env("aeropilot-env-server",
                    {"--address", "127.0.0.1:0", "--metrics-address", "127.0.0.1:0", "--drain-s", "0"});
  const std::string address = env.ListeningAddress(std::regex("^listening on (\\S+)$"));
  ASSERT_FALSE(address.empty());
  std::smatch m;
  const std::string line = env.Line();
  ASSERT_TRUE(std::regex_search(line, m, std::regex("metrics on http://(\\S+)/metrics"))) << line;
  const std::string metrics = m[1];

  const fs::path dir = fs::path(::testing::TempDir()) / ("prometheus." + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "prometheus.yml") << "global:\n  scrape_interval: 1s\n"
                                        << "scrape_configs:\n  - job_name: aeropilot-env\n"
                                        << "    static_configs:\n      - targets: ['" << metrics
                                        << "']\n";
  const std::string web = "127.0.0.1:" + std::to_string(FreeLoopbackPort());
  Child prometheus(prometheus_bin,
                   {"--config.file=" + (dir / "prometheus.yml").string(),
                    "--storage.tsdb.path=" + (dir / "data").string(),
                    "--web.listen-address=" + web, "--log.level=warn"},
                   (dir / "prometheus.log").string());

  auto stub = v1::EnvService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  // Step until Prometheus has two different samples of the counter (or 25 s
  // pass: then the test fails saying what Prometheus had).
  std::optional<double> first, last, up;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(25);
  while (std::chrono::steady_clock::now() < give_up && prometheus.Running()) {
    // Fresh episodes each round: an episode ends (truncated) after 200 steps.
    const std::vector<uint64_t> ids = env::testing::ResetOk(*stub, env::testing::NewEpisodes(8));
    ASSERT_EQ(ids.size(), 8u);
    for (int i = 0; i < 20; ++i) env::testing::StepOk(*stub, env::testing::StepAll(ids));
    last = Query(web, "aeropilot_env_steps_total{job=\"aeropilot-env\"}");
    if (!first && last && *last > 0) first = last;
    if (first && last && *last > *first) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  up = Query(web, "up{job=\"aeropilot-env\"}");
  ASSERT_TRUE(first.has_value()) << "Prometheus never had a sample of aeropilot_env_steps_total; "
                                 << "its log:\n" << ReadFile(dir / "prometheus.log");
  ASSERT_TRUE(last.has_value());
  EXPECT_GT(*last, *first) << "the counter did not rise between Prometheus' samples";
  EXPECT_EQ(up, 1.0);
  // What the interceptor counted reaches Prometheus too, with its labels.
  const std::optional<double> steps_ok = Query(
      web, "aeropilot_rpc_requests_total{service=\"aeropilot.v1.EnvService\",method=\"Step\","
           "code=\"OK\"}");
  ASSERT_TRUE(steps_ok.has_value());
  EXPECT_GE(*steps_ok, 20);
  stub.reset();  // a client still connected holds the shutdown to its grace
  env.Stop();
  fs::remove_all(dir);
}

TEST(Prometheus, AlertingRulesAndScrapeConfigPassPromtool) {
  const std::string promtool = FindProgram("promtool");
  if (promtool.empty()) {
    GTEST_SKIP() << "promtool is not installed (Debian's prometheus package has it)";
  }
  const fs::path deploy = fs::path(AEROPILOT_SOURCE_DIR) / "deploy" / "prometheus";
  std::string out;
  EXPECT_EQ(RunCommand(promtool + " check rules " + (deploy / "alerts.yml").string(), &out), 0) << out;
  EXPECT_NE(out.find("SUCCESS"), std::string::npos) << out;
  out.clear();
  // --syntax-only: the rule file path in the config is the container's.
  EXPECT_EQ(RunCommand(promtool + " check config --syntax-only " + (deploy / "prometheus.yml").string(), &out), 0)
      << out;
  out.clear();
  // The rules' own unit tests (alerts fire on the series they are meant for).
  EXPECT_EQ(RunCommand("cd " + deploy.string() + " && " + promtool + " test rules alerts_test.yml", &out), 0)
      << out;
  EXPECT_NE(out.find("SUCCESS"), std::string::npos) << out;
}

}  // namespace
}  // namespace aeropilot::testing
