// aeropilot-evaluate: one EvalService.Evaluate call from inside a deployment
// (the runtime image has no Python): sends a trainer actor checkpoint as
// bytes, or asks for the shipped baseline, over `--count` envelope starts and
// prints the summary as JSON. Exit 0 when the call succeeds (and, with
// --min-fraction-stable, enough episodes stayed stable); 1 otherwise; 2 on bad
// security settings. Takes the client security flags of aeropilot-train (TLS,
// mTLS, bearer token).
// The project's full report CLI is the place for figures and margins; this is
// the deployment check that the eval server works on what the trainer wrote.
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "deploy/probes/health_check.h"
#include "rpc/client_security.h"
#include "rpc/security_flags.h"

int main(int argc, char** argv) {
  std::string address = "127.0.0.1:50052";
  std::string checkpoint;
  bool baseline = false;
  unsigned count = 20;
  uint64_t seed = 1000000;
  double timeout_s = 60.0;
  double min_fraction_stable = -1.0;

  CLI::App app{"Evaluate a trainer checkpoint (or the baseline) on an aeropilot eval server"};
  app.add_option("--address", address, "eval server HOST:PORT")->capture_default_str();
  auto* ckpt = app.add_option("--checkpoint", checkpoint, "actor checkpoint file (sent as bytes)")
                   ->check(CLI::ExistingFile);
  auto* base = app.add_flag("--baseline", baseline, "evaluate the server's gain-scheduled baseline");
  ckpt->excludes(base);
  app.add_option("--count", count, "random envelope starts")
      ->check(CLI::Range(1u, 100000u))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed of the starts (the project's evaluation set starts at 1000000)")
      ->capture_default_str();
  app.add_option("--timeout-s", timeout_s, "deadline of the call")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  app.add_option("--min-fraction-stable", min_fraction_stable,
                 "fail unless at least this fraction of episodes is stable (default: no check)")
      ->check(CLI::Range(0.0, 1.0));
  aeropilot::rpc::ClientSecurityOptions security;
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  CLI11_PARSE(app, argc, argv);
  if (checkpoint.empty() && !baseline) {
    std::fprintf(stderr, "aeropilot-evaluate: give --checkpoint FILE or --baseline\n");
    return 1;
  }

  aeropilot::v1::EvaluateRequest request;
  request.set_count(count);
  request.set_seed(seed);
  auto* policy = request.mutable_policy();
  if (baseline) {
    policy->set_name("baseline");
    policy->mutable_baseline();
  } else {
    std::ifstream in(checkpoint, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
      std::fprintf(stderr, "aeropilot-evaluate: --checkpoint: cannot read %s\n", checkpoint.c_str());
      return 1;
    }
    policy->set_name(checkpoint);
    policy->set_checkpoint(std::move(bytes));
  }

  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  std::string channel_error;
  auto channel = aeropilot::rpc::CreateClientChannel(address, security, args, &channel_error);
  if (!channel) {
    std::fprintf(stderr, "aeropilot-evaluate: %s\n", channel_error.c_str());
    return 2;
  }
  auto stub = aeropilot::v1::EvalService::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
  context.set_wait_for_ready(true);
  auto reader = stub->Evaluate(&context, request);
  aeropilot::v1::EvaluateResponse response;
  aeropilot::v1::EvaluateResult result;
  bool have_result = false;
  while (reader->Read(&response)) {
    if (response.has_result()) {
      result = response.result();
      have_result = true;
    }
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) {
    std::fprintf(stderr, "aeropilot-evaluate: Evaluate failed: code %d: %s%s\n",
                 static_cast<int>(status.error_code()), status.error_message().c_str(),
                 aeropilot::deploy::ConnectionHint(channel).c_str());
    return 1;
  }
  if (!have_result) {
    std::fprintf(stderr, "aeropilot-evaluate: the stream ended without a result\n");
    return 1;
  }
  const auto& summary = result.summary();
  nlohmann::json out = {{"policy", result.policy_name()},
                        {"episodes", summary.episodes()},
                        {"fraction_stable", summary.fraction_stable()},
                        {"median_return", summary.median_return()}};
  for (const auto& m : summary.metrics()) {
    out["metrics"][m.metric()] = {{"median", m.median()}, {"p10", m.p10()}, {"p90", m.p90()}};
  }
  // Non-finite values (a median of +inf: never settled) come out as null.
  std::printf("%s\n", out.dump(2).c_str());
  if (summary.episodes() != count) {
    std::fprintf(stderr, "aeropilot-evaluate: %u episodes evaluated, %u requested\n",
                 summary.episodes(), count);
    return 1;
  }
  if (min_fraction_stable >= 0 && summary.fraction_stable() < min_fraction_stable) {
    std::fprintf(stderr, "aeropilot-evaluate: fraction stable %.3f below %.3f\n",
                 summary.fraction_stable(), min_fraction_stable);
    return 1;
  }
  return 0;
}
