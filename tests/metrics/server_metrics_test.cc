// The servers' /metrics endpoints, from outside: aeropilot-env-server and
// aeropilot-eval-server started with --metrics-address 127.0.0.1:0 (they
// print the bound address), driven by real gRPC clients (unary calls, a
// Session stream, requests refused for a bad argument, a limit and bytes that
// do not parse), then scraped over HTTP and read strictly (exposition.h):
// each counter moved by exactly what the test did, histograms consistent,
// every rejection counted with its code and limit. Without the flag there is
// no endpoint; a flag value that is not IP:PORT stops the server with a
// message naming the flag.
#include <regex>
#include <set>
#include <string>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "aeropilot/v1/eval.grpc.pb.h"
#include "tests/env/env_test_util.h"
#include "tests/env/server_process.h"
#include "tests/metrics/exposition.h"
#include "tests/metrics/http_get.h"

namespace aeropilot::testing {
namespace {

using env::testing::NewEpisodes;
using env::testing::ResetOk;
using env::testing::ResetStatus;
using env::testing::SessionClient;
using env::testing::StepAll;
using env::testing::StepOk;
using env::testing::StepStatus;

const std::string kEnv = "aeropilot.v1.EnvService";
const std::string kEval = "aeropilot.v1.EvalService";

// "IP:PORT" from the "metrics on http://IP:PORT/metrics" line.
std::string MetricsAddress(const std::string& line) {
  std::smatch m;
  static const std::regex kLine("metrics on http://(127\\.0\\.0\\.1:[0-9]+)/metrics$");
  if (!std::regex_search(line, m, kLine) || m[1].str().ends_with(":0")) {
    ADD_FAILURE() << "not a 'metrics on' line: '" << line << "'";
    return "";
  }
  return m[1];
}

// The "metrics on" line among the next start-up lines (a server may log
// others first, e.g. the eval server's limits).
std::string NextMetricsLine(ServerProcess& p) {
  std::string line;
  for (int i = 0; i < 8; ++i) {
    line = p.Line();
    if (line.find("metrics on ") != std::string::npos) break;
  }
  return line;
}

Exposition Scrape(const std::string& address) {
  absl::StatusOr<HttpResponse> r = HttpGet(address, "/metrics");
  EXPECT_TRUE(r.ok()) << r.status();
  if (!r.ok()) return {};
  EXPECT_EQ(r->status, 200);
  // prometheus-cpp 1.0 says "text/plain; charset=utf-8": Prometheus reads
  // text/plain as the 0.0.4 text format.
  EXPECT_EQ(r->content_type.rfind("text/plain", 0), 0u) << r->content_type;
  absl::StatusOr<Exposition> e = Exposition::Parse(r->body);
  EXPECT_TRUE(e.ok()) << e.status() << "\n" << r->body;
  return e.ok() ? *e : Exposition{};
}

Labels Call(const std::string& service, const std::string& method, const std::string& code) {
  return {{"service", service}, {"method", method}, {"code", code}};
}
Labels Rejected(const std::string& service, const std::string& method, const std::string& code,
                const std::string& limit) {
  return {{"service", service}, {"method", method}, {"code", code}, {"limit", limit}};
}

// A unary or server-streaming call with raw request bytes; its status.
grpc::Status CallWithBytes(grpc::Channel& channel, const std::string& path,
                           const std::string& bytes) {
  grpc::GenericStub generic(std::shared_ptr<grpc::Channel>(&channel, [](grpc::Channel*) {}));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  grpc::CompletionQueue cq;
  auto call = generic.PrepareCall(&ctx, path, &cq);
  void* tag = nullptr;
  bool ok = false;
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  call->WriteLast(request, grpc::WriteOptions(), reinterpret_cast<void*>(2));
  cq.Next(&tag, &ok);
  grpc::ByteBuffer response;
  for (;;) {
    call->Read(&response, reinterpret_cast<void*>(3));
    cq.Next(&tag, &ok);
    if (!ok) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  return status;
}

const std::string kNotAProtobuf = "\xff\xff\xff\xff\x0f not a protobuf";

TEST(EnvServerMetrics, CountersHistogramsAndRejectionsMoveByWhatTheClientsDid) {
  ServerProcess p("aeropilot-env-server", {"--address", "127.0.0.1:0", "--metrics-address",
                                           "127.0.0.1:0", "--max-batch", "4", "--drain-s", "0"});
  const std::string address = p.ListeningAddress(std::regex("^listening on (\\S+)$"));
  ASSERT_FALSE(address.empty());
  const std::string metrics = MetricsAddress(NextMetricsLine(p));
  ASSERT_FALSE(metrics.empty());
  // The endpoint is the process's second port, and serves only /metrics.
  EXPECT_EQ(p.ListeningPorts().size(), 2u);
  absl::StatusOr<HttpResponse> other = HttpGet(metrics, "/other");
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_EQ(other->status, 404);

  const Exposition before = Scrape(metrics);
  EXPECT_EQ(before.families().at("aeropilot_env_steps_total").type, "counter");
  EXPECT_EQ(before.families().at("aeropilot_env_live_episodes").type, "gauge");
  EXPECT_EQ(before.Value("aeropilot_env_steps_total"), 0);
  EXPECT_EQ(before.Value("aeropilot_env_max_episodes"), 16384);
  EXPECT_FALSE(before.HasSeries("aeropilot_rpc_requests_total", Call(kEnv, "Step", "OK")));

  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::EnvService::NewStub(channel);
  // Unary: 3 episodes, 2 steps of all three (6 env-steps).
  const std::vector<uint64_t> ids = ResetOk(*stub, NewEpisodes(3));
  ASSERT_EQ(ids.size(), 3u);
  StepOk(*stub, StepAll(ids));
  StepOk(*stub, StepAll(ids));
  // Refused: an empty batch (INVALID_ARGUMENT), bytes that do not parse (the
  // parse-status interceptor's INVALID_ARGUMENT, not gRPC's UNIMPLEMENTED),
  // a Reset over --max-batch (RESOURCE_EXHAUSTED naming "episodes").
  EXPECT_EQ(StepStatus(*stub, v1::StepRequest{}).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(CallWithBytes(*channel, "/" + kEnv + "/Step", kNotAProtobuf).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  const grpc::Status over = ResetStatus(*stub, NewEpisodes(5));
  ASSERT_EQ(over.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(over.error_message().rfind("episodes: ", 0), 0u) << over.error_message();
  {
    // A Session: 2 episodes, 3 steps of both (6 env-steps), one step request
    // over the batch limit answered in-band (the stream goes on), then ended.
    SessionClient session(*stub);
    const std::vector<uint64_t> sids = session.ResetIds(NewEpisodes(2));
    ASSERT_EQ(sids.size(), 2u);
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(session.Step(StepAll(sids)).has_step());
    const v1::SessionResponse refused = session.Step(StepAll({1, 2, 3, 4, 5}));
    ASSERT_EQ(refused.error().code(), static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED));
    EXPECT_EQ(refused.error().message().rfind("steps: ", 0), 0u) << refused.error().message();
    const Exposition during = Scrape(metrics);
    EXPECT_EQ(during.Value("aeropilot_env_live_sessions"), 1);
    EXPECT_EQ(during.Value("aeropilot_env_live_episodes"), 5);
    EXPECT_EQ(during.Value("aeropilot_rpc_requests_in_flight", {{"service", kEnv}, {"method", "Session"}}), 1);
    EXPECT_TRUE(session.End().ok());
  }

  const Exposition after = Scrape(metrics);
  EXPECT_EQ(after.Value("aeropilot_env_steps_total"), 12);
  EXPECT_EQ(after.Value("aeropilot_env_episodes_created_total"), 5);
  EXPECT_EQ(after.Value("aeropilot_env_sessions_opened_total"), 1);
  EXPECT_EQ(after.Value("aeropilot_env_live_sessions"), 0);
  EXPECT_EQ(after.Value("aeropilot_env_live_episodes"), 3);  // the Session's were freed with it
  EXPECT_EQ(after.Value("aeropilot_env_episodes_expired_total"), 0);

  const std::string requests = "aeropilot_rpc_requests_total";
  EXPECT_EQ(after.Value(requests, Call(kEnv, "Reset", "OK")), 1);
  EXPECT_EQ(after.Value(requests, Call(kEnv, "Reset", "RESOURCE_EXHAUSTED")), 1);
  EXPECT_EQ(after.Value(requests, Call(kEnv, "Step", "OK")), 2);
  EXPECT_EQ(after.Value(requests, Call(kEnv, "Step", "INVALID_ARGUMENT")), 2);
  EXPECT_EQ(after.Value(requests, Call(kEnv, "Session", "OK")), 1);  // a stream is one call
  EXPECT_FALSE(after.HasSeries(requests, Call(kEnv, "Step", "UNIMPLEMENTED")));
  // A stream the client cancels counts CANCELLED (its reactor finishes it OK:
  // its reads ended), once the server has seen it go (asynchronously, hence
  // the polling).
  {
    SessionClient cancelled(*stub);
    ASSERT_EQ(cancelled.ResetIds(NewEpisodes(1)).size(), 1u);
    cancelled.Cancel();
  }
  EXPECT_TRUE(env::testing::Eventually([&] {
    return Scrape(metrics).Value(requests, Call(kEnv, "Session", "CANCELLED")) == 1;
  })) << "Session OK " << Scrape(metrics).Value(requests, Call(kEnv, "Session", "OK"))
      << ", in flight "
      << Scrape(metrics).Value("aeropilot_rpc_requests_in_flight", {{"service", kEnv}, {"method", "Session"}});
  const Exposition last = Scrape(metrics);
  EXPECT_EQ(last.Value("aeropilot_env_sessions_opened_total"), 2);
  EXPECT_EQ(last.Value("aeropilot_env_live_episodes"), 3);
  // Given up by its client, not refused by the server.
  EXPECT_EQ(last.families().at("aeropilot_rpc_rejected_requests_total").samples.size(), 3u);
  for (const char* method : {"Reset", "Step", "Session"}) {
    EXPECT_EQ(last.Value("aeropilot_rpc_requests_in_flight", {{"service", kEnv}, {"method", method}}), 0)
        << method;
  }

  // The histogram of Step OK: two observations (exposition.h checked the
  // buckets are cumulative up to +Inf == _count), each under a minute.
  const std::string duration = "aeropilot_rpc_request_duration_seconds";
  EXPECT_EQ(after.families().at(duration).type, "histogram");
  EXPECT_EQ(after.Value(duration + "_count", Call(kEnv, "Step", "OK")), 2);
  Labels le60 = Call(kEnv, "Step", "OK");
  le60["le"] = "60";
  EXPECT_EQ(after.Value(duration + "_bucket", le60), 2);
  EXPECT_GT(after.Value(duration + "_sum", Call(kEnv, "Step", "OK")), 0);
  EXPECT_LT(after.Value(duration + "_sum", Call(kEnv, "Step", "OK")), 120);

  const std::string rejected = "aeropilot_rpc_rejected_requests_total";
  EXPECT_EQ(after.Value(rejected, Rejected(kEnv, "Step", "INVALID_ARGUMENT", "")), 2);
  EXPECT_EQ(after.Value(rejected, Rejected(kEnv, "Reset", "RESOURCE_EXHAUSTED", "episodes")), 1);
  EXPECT_EQ(after.Value(rejected, Rejected(kEnv, "Session", "RESOURCE_EXHAUSTED", "steps")), 1);
  EXPECT_EQ(after.families().at(rejected).samples.size(), 3u);
  EXPECT_EQ(after.Value("aeropilot_limit_rejections_total", {{"limit", "episodes"}}), 1);
  EXPECT_EQ(after.Value("aeropilot_limit_rejections_total", {{"limit", "steps"}}), 1);
  EXPECT_EQ(after.families().at("aeropilot_limit_rejections_total").samples.size(), 2u);
  stub.reset();
  channel.reset();  // a client still connected holds the shutdown to its grace
  p.Stop();
}

TEST(EnvServerMetrics, OffWithoutTheFlagAndABadAddressStopsTheServerNamingTheFlag) {
  ServerProcess off("aeropilot-env-server", {"--address", "127.0.0.1:0"});
  ASSERT_FALSE(off.ListeningAddress(std::regex("^listening on (\\S+)$")).empty());
  EXPECT_EQ(off.ListeningPorts().size(), 1u);
  off.Stop();
  EXPECT_EQ(off.RestOfStdout(), "");  // no "metrics on" line

  ServerProcess bad("aeropilot-env-server",
                    {"--address", "127.0.0.1:0", "--metrics-address", "localhost:9464"});
  EXPECT_EQ(bad.Wait(std::chrono::seconds(10)), 1);
  EXPECT_NE(bad.Stderr().find("metrics-address: 'localhost:9464' is not IPV4:PORT"),
            std::string::npos)
      << bad.Stderr();
  EXPECT_EQ(bad.RestOfStdout(), "");  // it never listened
}

TEST(EvalServerMetrics, EvaluateCallsAreCountedTimedAndRejectedByLimit) {
  ServerProcess p("aeropilot-eval-server",
                  {"--address", "127.0.0.1:0", "--metrics-address", "127.0.0.1:0",
                   "--max-episodes", "4", "--threads-per-request", "1", "--drain-s", "0"});
  const std::string address = p.ListeningAddress(std::regex("listening on (127\\.0\\.0\\.1:[0-9]+),"));
  ASSERT_FALSE(address.empty());
  const std::string metrics = MetricsAddress(NextMetricsLine(p));
  ASSERT_FALSE(metrics.empty());

  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::EvalService::NewStub(channel);
  const auto evaluate = [&](int count) {
    grpc::ClientContext ctx;
    v1::EvaluateRequest req;
    req.mutable_policy()->mutable_baseline();
    req.set_count(count);
    auto reader = stub->Evaluate(&ctx, req);
    v1::EvaluateResponse resp;
    while (reader->Read(&resp)) {
    }
    return reader->Finish();
  };
  EXPECT_TRUE(evaluate(2).ok());
  const grpc::Status over = evaluate(5);
  ASSERT_EQ(over.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(over.error_message().rfind("count: ", 0), 0u) << over.error_message();
  EXPECT_EQ(CallWithBytes(*channel, "/" + kEval + "/Evaluate", kNotAProtobuf).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);

  const Exposition after = Scrape(metrics);
  const std::string requests = "aeropilot_rpc_requests_total";
  EXPECT_EQ(after.Value(requests, Call(kEval, "Evaluate", "OK")), 1);
  EXPECT_EQ(after.Value(requests, Call(kEval, "Evaluate", "RESOURCE_EXHAUSTED")), 1);
  EXPECT_EQ(after.Value(requests, Call(kEval, "Evaluate", "INVALID_ARGUMENT")), 1);
  EXPECT_EQ(after.Value("aeropilot_rpc_request_duration_seconds_count", Call(kEval, "Evaluate", "OK")), 1);
  EXPECT_EQ(after.Value("aeropilot_rpc_requests_in_flight", {{"service", kEval}, {"method", "Evaluate"}}), 0);
  const std::string rejected = "aeropilot_rpc_rejected_requests_total";
  EXPECT_EQ(after.Value(rejected, Rejected(kEval, "Evaluate", "RESOURCE_EXHAUSTED", "count")), 1);
  EXPECT_EQ(after.Value(rejected, Rejected(kEval, "Evaluate", "INVALID_ARGUMENT", "")), 1);
  EXPECT_EQ(after.Value("aeropilot_limit_rejections_total", {{"limit", "count"}}), 1);
  EXPECT_FALSE(after.Has("aeropilot_env_steps_total"));  // env metrics are the env server's
  stub.reset();
  channel.reset();  // a client still connected holds the shutdown to its grace
  p.Stop();
}

}  // namespace
}  // namespace aeropilot::testing
