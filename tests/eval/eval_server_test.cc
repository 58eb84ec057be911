// The aeropilot-eval-server binary: with port 0 it prints the one port it
// bound (and listens on no other); a second server on a port already taken
// exits non-zero naming the address instead of sharing the port; request
// bytes that do not parse are INVALID_ARGUMENT naming the method; SIGTERM
// flips health, lets running calls finish within the grace, then exits 0.
#include <signal.h>

#include <future>
#include <regex>
#include <set>
#include <string>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "tests/env/server_process.h"

namespace aeropilot::eval {
namespace {

using grpc::health::v1::HealthCheckResponse;

class EvalServerProcess : public ::aeropilot::testing::ServerProcess {
 public:
  explicit EvalServerProcess(std::vector<std::string> args)
      : ServerProcess("aeropilot-eval-server", std::move(args)) {}
};

// "127.0.0.1:PORT" from the "listening on" log line (spdlog, on stdout).
std::string ListeningAddress(EvalServerProcess& p) {
  return p.ListeningAddress(std::regex("listening on (127\\.0\\.0\\.1:[0-9]+),"));
}

int CheckHealth(const std::string& address) {
  auto stub = grpc::health::v1::Health::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::health::v1::HealthCheckRequest req;
  HealthCheckResponse resp;
  if (!stub->Check(&ctx, req, &resp).ok()) return -1;
  return resp.status();
}

TEST(EvalServerBinary, PortZeroPrintsTheOnePortItBound) {
  EvalServerProcess p({"--address", "127.0.0.1:0"});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  EXPECT_EQ(p.ListeningPorts(), std::set<int>{port});
  EXPECT_EQ(CheckHealth(address), HealthCheckResponse::SERVING);
  p.Signal(SIGTERM);
  EXPECT_EQ(p.Wait(std::chrono::seconds(15)), 0);
}

TEST(EvalServerBinary, SecondServerOnATakenPortExitsNonZeroNamingTheAddress) {
  EvalServerProcess first({"--address", "127.0.0.1:0"});
  const std::string address = ListeningAddress(first);
  ASSERT_FALSE(address.empty());
  // With gRPC's default (SO_REUSEPORT) the second would share the port and serve.
  EvalServerProcess second({"--address", address});
  const int status = second.Wait();
  if (status == -1) second.Signal(SIGKILL);  // still running: it took the port
  EXPECT_EQ(status, 1);
  const std::string out = second.RestOfStdout();
  EXPECT_EQ(out.find("listening on"), std::string::npos) << out;
  EXPECT_NE(out.find("cannot listen on " + address), std::string::npos)
      << "stdout:\n" << out << "stderr:\n" << second.Stderr();
  EXPECT_EQ(CheckHealth(address), HealthCheckResponse::SERVING);  // the first, alone
  first.Signal(SIGTERM);
  EXPECT_EQ(first.Wait(std::chrono::seconds(15)), 0);
}

// One server-streaming call with raw request bytes; returns its status.
grpc::Status CallWithBytes(const std::string& address, const std::string& method,
                           const std::string& bytes) {
  grpc::GenericStub generic(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto call = generic.PrepareCall(&ctx, method, &cq);
  void* tag = nullptr;
  bool ok = false;
  auto step = [&](intptr_t expect) {
    cq.Next(&tag, &ok);
    EXPECT_EQ(reinterpret_cast<intptr_t>(tag), expect);
    return ok;
  };
  call->StartCall(reinterpret_cast<void*>(1));
  step(1);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  call->WriteLast(request, grpc::WriteOptions(), reinterpret_cast<void*>(2));
  step(2);
  grpc::ByteBuffer response;
  for (;;) {
    call->Read(&response, reinterpret_cast<void*>(3));
    if (!step(3)) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  step(4);
  return status;
}

TEST(EvalServerBinary, RequestBytesThatDoNotParseAreInvalidArgumentNamingTheMethod) {
  EvalServerProcess p({"--address", "127.0.0.1:0"});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  for (const std::string name : {"Evaluate", "Robustness", "Margins"}) {
    SCOPED_TRACE(name);
    const std::string method = "/aeropilot.v1.EvalService/" + name;
    // gRPC's sync API alone would answer INTERNAL with no message.
    const grpc::Status st = CallWithBytes(address, method, "\xff\xff\xff\xff\x0f not a protobuf");
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message(),
              "request: missing, or its bytes do not parse as the request message of " + method);
  }
  // A request that parses is served as before, through the same interceptor.
  v1::EvaluateRequest req;
  req.mutable_policy()->mutable_baseline();
  req.set_count(2);
  const grpc::Status st = CallWithBytes(address, "/aeropilot.v1.EvalService/Evaluate", req.SerializeAsString());
  EXPECT_TRUE(st.ok()) << st.error_message();
  p.Signal(SIGTERM);
  EXPECT_EQ(p.Wait(std::chrono::seconds(15)), 0);
}

// An Evaluate of `count` baseline episodes on its own thread; the
// constructor returns once the first Progress message has arrived (the call
// is then running on the server).
class RunningEvaluate {
 public:
  RunningEvaluate(const std::string& address, int count) {
    std::future<void> started = running_.get_future();
    call_ = std::async(std::launch::async, [this, address, count] { return Run(address, count); });
    started.wait();
  }
  std::future<grpc::Status>& call() { return call_; }
  // True once the call has delivered a result with all `count` episodes.
  bool got_result() const { return got_result_; }

 private:
  grpc::Status Run(const std::string& address, int count) {
    auto stub = v1::EvalService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    v1::EvaluateRequest req;
    req.mutable_policy()->mutable_baseline();
    req.set_count(count);
    auto reader = stub->Evaluate(&ctx, req);
    v1::EvaluateResponse resp;
    bool signalled = false;
    while (reader->Read(&resp)) {
      if (resp.has_progress() && !signalled) {
        running_.set_value();
        signalled = true;
      }
      if (resp.has_result()) got_result_ = resp.result().summary().episodes() == static_cast<uint32_t>(count);
    }
    if (!signalled) running_.set_value();
    return reader->Finish();
  }

  std::promise<void> running_;
  bool got_result_ = false;
  std::future<grpc::Status> call_;  // last: joined (destroyed) before the members it uses
};

TEST(EvalServerBinary, SigtermFlipsHealthLetsRunningCallsFinishThenExitsZero) {
  EvalServerProcess p({"--address", "127.0.0.1:0", "--drain-s", "0.5", "--shutdown-grace-s", "60",
                       "--threads-per-request", "1"});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  RunningEvaluate evaluate(address, 4000);
  p.Signal(SIGTERM);
  // During the drain the server still answers, NOT_SERVING.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(CheckHealth(address), HealthCheckResponse::NOT_SERVING);
  // Past the drain the call is still running (seconds of work): the shutdown waits for it.
  EXPECT_EQ(evaluate.call().wait_for(std::chrono::milliseconds(600)), std::future_status::timeout);
  const grpc::Status st = evaluate.call().get();
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(evaluate.got_result()) << "the call in flight at SIGTERM did not deliver its result";
  EXPECT_EQ(p.Wait(std::chrono::seconds(30)), 0);
}

TEST(EvalServerBinary, SigtermCancelsACallPastTheGraceAndStillExitsZero) {
  EvalServerProcess p({"--address", "127.0.0.1:0", "--shutdown-grace-s", "0.5"});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  RunningEvaluate evaluate(address, 100000);  // minutes of work: only the shutdown can end it
  const auto t0 = std::chrono::steady_clock::now();
  p.Signal(SIGTERM);
  EXPECT_EQ(p.Wait(std::chrono::seconds(15)), 0);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  const grpc::Status st = evaluate.call().get();
  EXPECT_FALSE(st.ok());
  EXPECT_FALSE(evaluate.got_result());
}

}  // namespace
}  // namespace aeropilot::eval
