// aeropilot-env-stats: asks every replica behind a service name for its
// EnvService.Stats counters and prints them as one JSON array, so a
// deployment check can see from the servers' own counters that each replica
// served episodes. Waits (up to --wait-s) until at least --expect replicas
// resolve and all of them answer. Takes the client security flags of
// aeropilot-train (TLS, mTLS, bearer token; Stats needs the token when the
// servers ask for one). Exit 0: enough replicas answered; 1: not; 2: bad
// security settings.
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "aeropilot/v1/env.grpc.pb.h"
#include "deploy/probes/health_check.h"
#include "deploy/probes/resolve_addresses.h"
#include "rpc/client_security.h"
#include "rpc/security_flags.h"

namespace {

struct Poll {
  nlohmann::json replicas = nlohmann::json::array();
  std::string problem;  // empty: every resolved replica answered
};

// One channel per replica address for the whole run: a retry reuses the
// connection (and TLS session) a replica already has, and a replica that
// appears later gets its own.
using Channels = std::map<std::string, std::shared_ptr<grpc::Channel>>;

// gRPC's reconnect backoff grows to 120 s; a replica that is still starting
// must be retried about as often as the probe polls.
grpc::ChannelArguments ProbeChannelArguments() {
  grpc::ChannelArguments arguments;
  arguments.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return arguments;
}

Poll PollOnce(const std::string& host, int port, int timeout_ms,
              const aeropilot::rpc::ClientSecurityOptions& security, Channels* channels) {
  Poll poll;
  const auto addresses = aeropilot::deploy::ResolveAddresses(host, port);
  if (!addresses.ok()) {
    poll.problem = std::string(addresses.status().message());
    return poll;
  }
  for (const auto& address : *addresses) {
    auto& channel = (*channels)[address];
    if (!channel) {
      auto made = aeropilot::rpc::CreateClientChannel(address, security, ProbeChannelArguments());
      if (!made.ok()) {  // checked before the first poll; files may change meanwhile
        poll.problem = std::string(made.status().message());
        continue;
      }
      channel = *std::move(made);
    }
    auto stub = aeropilot::v1::EnvService::NewStub(channel);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(timeout_ms));
    context.set_wait_for_ready(true);
    aeropilot::v1::StatsResponse stats;
    const grpc::Status status = stub->Stats(&context, aeropilot::v1::StatsRequest{}, &stats);
    if (!status.ok()) {
      poll.problem = address + ": Stats failed: code " + std::to_string(status.error_code()) +
                     ": " + status.error_message() + aeropilot::deploy::ConnectionHint(channel);
      continue;
    }
    poll.replicas.push_back({{"address", address},
                             {"server_id", stats.server_id()},
                             {"episodes_created", stats.episodes_created()},
                             {"env_steps", stats.env_steps()},
                             {"sessions_opened", stats.sessions_opened()},
                             {"live_episodes", stats.live_episodes()},
                             {"live_sessions", stats.live_sessions()},
                             {"episodes_expired", stats.episodes_expired()}});
  }
  return poll;
}

}  // namespace

int main(int argc, char** argv) {
  std::string host = "env-server";
  int port = 50051;
  int expect = 1;
  double wait_s = 30.0;
  int timeout_ms = 2000;

  CLI::App app{"Print EnvService.Stats of every replica a host name resolves to, as JSON"};
  app.add_option("--host", host, "DNS name of the env servers (one A record per replica)")
      ->capture_default_str();
  app.add_option("--port", port, "gRPC port")->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--expect", expect, "fail unless at least this many replicas answer")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--wait-s", wait_s, "keep retrying this long for --expect replicas")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "deadline of each Stats call")
      ->check(CLI::Range(1, 600000))
      ->capture_default_str();
  aeropilot::rpc::ClientSecurityOptions security;
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  CLI11_PARSE(app, argc, argv);

  // Each replica is called by its IP address, so by default the server
  // certificate is checked against --host, the name clients use.
  if (security.uses_tls() && security.tls_server_name.empty()) security.tls_server_name = host;
  if (auto checked = aeropilot::rpc::CreateClientChannel(host + ":" + std::to_string(port),
                                                         security, grpc::ChannelArguments());
      !checked.ok()) {
    std::fprintf(stderr, "aeropilot-env-stats: %s\n",
                 std::string(checked.status().message()).c_str());
    return 2;
  }

  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  Channels channels;
  Poll poll;
  for (;;) {
    poll = PollOnce(host, port, timeout_ms, security, &channels);
    const bool enough = poll.problem.empty() && static_cast<int>(poll.replicas.size()) >= expect;
    if (enough || std::chrono::steady_clock::now() >= give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  std::printf("%s\n", poll.replicas.dump(2).c_str());
  if (!poll.problem.empty()) {
    std::fprintf(stderr, "aeropilot-env-stats: %s\n", poll.problem.c_str());
    return 1;
  }
  if (static_cast<int>(poll.replicas.size()) < expect) {
    std::fprintf(stderr, "aeropilot-env-stats: %zu replica(s) answered, expected %d\n",
                 poll.replicas.size(), expect);
    return 1;
  }
  return 0;
}
