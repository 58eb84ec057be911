// aeropilot-load-env: the load test of aeropilot-env-server (issue 4 "Load").
// Starts the server on loopback, then per round: 16 clients (own connections)
// create 10,000 live episodes between them, step them for 60 s, close them.
// Reports errors, p50/p99 step-request latency, server RSS at each phase,
// memory per live episode, and whether memory stays flat from one round to
// the next once the episodes are closed. Bounded: every RPC has a deadline,
// every phase a time limit, and the server dies with the driver.
//
//   aeropilot-load-env --server-bin build/bin/aeropilot-env-server --out load.json
// Exit code 0 only if there were no errors and the memory checks passed.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <grpcpp/create_channel.h>
#include <nlohmann/json.hpp>

#include "aeropilot/v1/env.grpc.pb.h"
#include "bench/load_client.h"
#include "bench/load_server_process.h"
#include "rpc/client_security.h"
#include "rpc/security_flags.h"

namespace {

using aeropilot::bench::LoadApi;
using aeropilot::bench::LoadClient;
using aeropilot::bench::LoadClientConfig;
using aeropilot::bench::ServerProcess;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct Settings {
  std::string server_bin;
  std::vector<std::string> server_args;
  int clients = 16;
  int episodes = 10000;
  int batch = 125;
  double duration_s = 60.0;
  int rounds = 2;
  double later_round_s = 10.0;
  std::string api = "session";
  uint64_t seed = 1;
  int deadline_s = 30;
  // Memory is "flat" when RSS after closing round k stays within this many
  // KiB per live episode of round 1's (glibc keeps freed pages, so "flat"
  // means "reused, not growing", not "returned to the kernel").
  double flat_tolerance_kib_per_episode = 0.2;
  std::string out;
  std::string server_log = "load-env-server.log";
};

// Runs `work(client)` on every client in its own thread and waits.
template <class Work>
void OnEveryClient(std::vector<std::unique_ptr<LoadClient>>& clients, Work work) {
  std::vector<std::thread> threads;
  for (auto& c : clients) threads.emplace_back([&c, &work] { work(*c); });
  for (auto& t : threads) t.join();
}

json Percentiles(std::vector<float> v) {
  if (v.empty()) return json::object();
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<size_t>(std::floor(q * (v.size() - 1) + 0.5)))];
  };
  double sum = 0;
  for (float x : v) sum += x;
  return {{"count", v.size()}, {"mean_us", sum / v.size()}, {"p50_us", at(0.50)},
          {"p90_us", at(0.90)}, {"p99_us", at(0.99)}, {"p999_us", at(0.999)},
          {"max_us", v.back()}};
}

bool LiveEpisodes(const std::string& target, const aeropilot::rpc::ClientSecurityOptions& security,
                  uint64_t* live) {
  auto channel = aeropilot::rpc::CreateClientChannel(target, security, {});
  if (!channel.ok()) return false;
  auto stub = aeropilot::v1::EnvService::NewStub(*channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  aeropilot::v1::StatsRequest request;
  aeropilot::v1::StatsResponse response;
  if (!stub->Stats(&context, request, &response).ok()) return false;
  *live = response.live_episodes();
  return true;
}

std::string DefaultServerBin(const char* argv0) {
  std::error_code ec;
  auto self = std::filesystem::canonical("/proc/self/exe", ec);
  if (ec) self = argv0;
  return (self.parent_path() / "aeropilot-env-server").string();
}

}  // namespace

int main(int argc, char** argv) {
  Settings s;
  s.server_bin = DefaultServerBin(argv[0]);
  CLI::App app{"Load test of aeropilot-env-server on loopback (bounded in count and time)"};
  app.add_option("--server-bin", s.server_bin, "aeropilot-env-server binary")->capture_default_str();
  app.add_option("--server-arg", s.server_args, "Extra server flag (repeatable), e.g. --server-arg=--threads=1");
  app.add_option("--clients", s.clients, "Concurrent clients (own connections)")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--episodes", s.episodes, "Live episodes over all clients")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--batch", s.batch, "Episodes per Step request")->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--duration-s", s.duration_s, "Stepping time of round 1")->capture_default_str()->check(CLI::Range(0.1, 3600.0));
  app.add_option("--rounds", s.rounds, "Create/step/close rounds (>= 2 to check memory is flat)")->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--later-round-s", s.later_round_s, "Stepping time of rounds 2..")->capture_default_str()->check(CLI::Range(0.1, 3600.0));
  app.add_option("--api", s.api, "session (bidirectional stream) or unary")->capture_default_str()->check(CLI::IsMember({"session", "unary"}));
  app.add_option("--seed", s.seed, "Episode seed base")->capture_default_str();
  app.add_option("--deadline-s", s.deadline_s, "Deadline of every RPC")->capture_default_str()->check(CLI::Range(1, 600));
  app.add_option("--flat-tolerance-kib", s.flat_tolerance_kib_per_episode, "Allowed RSS growth after close, KiB per episode")->capture_default_str();
  app.add_option("--out", s.out, "Write the JSON report here (settings included)");
  app.add_option("--server-log", s.server_log, "Server stderr")->capture_default_str();
  // The client half; the server's flags go through --server-arg (e.g.
  // --server-arg=--tls-cert=server.pem --server-arg=--auth-token-file=token).
  aeropilot::rpc::ClientSecurityOptions security;
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  CLI11_PARSE(app, argc, argv);
  if (s.episodes < s.clients) {
    std::cerr << "--episodes: must be at least --clients (" << s.clients << ")\n";
    return 2;
  }

  std::vector<std::string> server_args = {"--address", "127.0.0.1:0", "--log-level", "warn"};
  server_args.insert(server_args.end(), s.server_args.begin(), s.server_args.end());
  ServerProcess server;
  if (const absl::Status started =
          server.Start(s.server_bin, server_args, s.server_log, std::chrono::seconds(30));
      !started.ok()) {
    std::cerr << started.message() << "\n";
    return 1;
  }
  const auto log = [](const std::string& line) { std::cerr << "[load] " << line << std::endl; };
  log("server pid " + std::to_string(server.pid()) + " on " + server.address());

  json report;
  report["settings"] = {{"clients", s.clients},       {"episodes", s.episodes},
                        {"batch", s.batch},           {"duration_s", s.duration_s},
                        {"rounds", s.rounds},         {"later_round_s", s.later_round_s},
                        {"api", s.api},               {"seed", s.seed},
                        {"deadline_s", s.deadline_s}, {"server_args", server_args},
                        {"server_bin", s.server_bin}, {"hardware_threads", std::thread::hardware_concurrency()},
                        {"client_tls", security.uses_tls()},
                        {"client_token", !security.auth_token.empty() || !security.auth_token_file.empty()}};
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const long rss_idle = server.RssKib();
  report["rss_kib_idle"] = rss_idle;

  uint64_t errors = 0;
  std::string first_error;
  std::vector<float> all_latency;
  json rounds = json::array();
  long rss_closed_first = -1;
  bool flat = true;
  bool all_closed = true;

  for (int round = 0; round < s.rounds; ++round) {
    std::vector<std::unique_ptr<LoadClient>> clients;
    for (int c = 0; c < s.clients; ++c) {
      LoadClientConfig config;
      config.target = server.address();
      config.api = s.api == "unary" ? LoadApi::kUnary : LoadApi::kSession;
      // Spread the episodes evenly; the first clients take the remainder.
      config.episodes = s.episodes / s.clients + (c < s.episodes % s.clients ? 1 : 0);
      config.batch = s.batch;
      config.seed = s.seed * 1000 + static_cast<uint64_t>(round) * s.clients + c;
      config.rpc_deadline = std::chrono::seconds(s.deadline_s);
      config.client_index = c;
      config.security = security;
      clients.push_back(std::make_unique<LoadClient>(config));
    }
    json r;
    const auto t_create = Clock::now();
    OnEveryClient(clients, [](LoadClient& c) { c.Open() && c.CreateEpisodes(); });
    r["create_s"] = std::chrono::duration<double>(Clock::now() - t_create).count();
    uint64_t live = 0;
    if (LiveEpisodes(server.address(), security, &live)) r["live_episodes"] = live;
    r["rss_kib_live"] = server.RssKib();

    const double seconds = round == 0 ? s.duration_s : s.later_round_s;
    const auto t_step = Clock::now();
    const auto stop_at = t_step + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds));
    OnEveryClient(clients, [stop_at](LoadClient& c) { c.StepUntil(stop_at); });
    const double stepped_s = std::chrono::duration<double>(Clock::now() - t_step).count();
    r["rss_kib_after_stepping"] = server.RssKib();

    OnEveryClient(clients, [](LoadClient& c) { c.CloseEpisodes(); });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    uint64_t live_after = 0;
    const bool stats_ok = LiveEpisodes(server.address(), security, &live_after);
    all_closed = all_closed && stats_ok && live_after == 0;
    r["live_episodes_after_close"] = stats_ok ? json(live_after) : json(nullptr);
    const long rss_closed = server.RssKib();
    r["rss_kib_after_close"] = rss_closed;

    uint64_t steps = 0, requests = 0, resets = 0, round_errors = 0;
    std::vector<float> latency;
    for (auto& c : clients) {
      const auto& res = c->result();
      steps += res.env_steps;
      requests += res.step_requests;
      resets += res.episodes_reset;
      round_errors += res.errors;
      if (first_error.empty() && !res.first_error.empty()) first_error = res.first_error;
      latency.insert(latency.end(), res.step_latency_us.begin(), res.step_latency_us.end());
    }
    errors += round_errors;
    r["stepping_s"] = stepped_s;
    r["env_steps"] = steps;
    r["env_steps_per_s"] = steps / stepped_s;
    r["step_requests"] = requests;
    r["episodes_auto_reset"] = resets;
    r["errors"] = round_errors;
    r["step_latency"] = Percentiles(latency);
    r["rss_kib_per_live_episode"] =
        (r["rss_kib_live"].get<long>() - (round == 0 ? rss_idle : rss_closed_first)) /
        static_cast<double>(s.episodes);
    if (round == 0) {
      rss_closed_first = rss_closed;
    } else if (rss_closed - rss_closed_first > s.flat_tolerance_kib_per_episode * s.episodes) {
      flat = false;
    }
    all_latency.insert(all_latency.end(), latency.begin(), latency.end());
    log("round " + std::to_string(round + 1) + ": " + r.dump());
    rounds.push_back(r);
  }
  report["rounds"] = rounds;
  report["step_latency_all_rounds"] = Percentiles(all_latency);
  report["errors"] = errors;
  if (!first_error.empty()) report["first_error"] = first_error;
  report["memory_flat_after_close"] = flat;
  report["all_episodes_closed"] = all_closed;
  report["rss_kib_peak"] = server.PeakRssKib();
  const int exit_code = server.Stop(std::chrono::seconds(30));
  report["server_exit_code_after_sigterm"] = exit_code;

  const std::string text = report.dump(2);
  std::cout << text << std::endl;
  if (!s.out.empty()) std::ofstream(s.out) << text << "\n";
  const bool ok = errors == 0 && flat && all_closed && exit_code == 0;
  log(ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
