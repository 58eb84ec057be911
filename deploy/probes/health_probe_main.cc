// aeropilot-health-probe: exit status 0 iff a gRPC server answers
// grpc.health.v1.Health/Check with SERVING. Used as the image's HEALTHCHECK
// (Debian has no grpc_health_probe) and by deploy/test.sh to wait for servers.
// Takes the client security flags of aeropilot-train: the servers leave
// health open (no token needed), but a TLS server needs --tls-ca or --tls.
// Exit 1 on anything else, bad security settings included (Docker reserves
// exit status 2 of a HEALTHCHECK).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <string>

#include "deploy/probes/health_check.h"
#include "rpc/security_flags.h"

int main(int argc, char** argv) {
  std::string address = "127.0.0.1:50051";
  std::string service;
  int timeout_ms = 2000;
  bool quiet = false;
  aeropilot::rpc::ClientSecurityOptions security;

  CLI::App app{"Check a gRPC server through grpc.health.v1 (exit 0: SERVING, 1: not)"};
  app.add_option("--address", address, "gRPC target, e.g. 127.0.0.1:50051 or dns:///env-server:50051")
      ->capture_default_str();
  app.add_option("--service", service, "service name to ask about; empty: the whole server")
      ->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "deadline of the whole check")
      ->check(CLI::Range(1, 600000))
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "print nothing when serving");
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  CLI11_PARSE(app, argc, argv);

  const auto result = aeropilot::deploy::CheckHealth(address, service,
                                                     std::chrono::milliseconds(timeout_ms), security);
  if (result.bad_settings) {
    std::fprintf(stderr, "aeropilot-health-probe: %s\n", result.detail.c_str());
    return 1;
  }
  if (!result.serving) {
    std::fprintf(stderr, "%s: not serving: %s\n", address.c_str(), result.detail.c_str());
    return 1;
  }
  if (!quiet) std::printf("%s: SERVING\n", address.c_str());
  return 0;
}
