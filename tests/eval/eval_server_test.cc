// The aeropilot-eval-server binary: with port 0 it prints the one port it
// bound (and listens on no other); a second server on a port already taken
// exits non-zero naming the address instead of sharing the port.
#include <signal.h>

#include <regex>
#include <set>
#include <string>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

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
  const std::string line = p.Line();
  std::smatch m;
  const std::regex re("listening on (127\\.0\\.0\\.1:([0-9]+)),");
  if (!std::regex_search(line, m, re) || m[2] == "0") {
    ADD_FAILURE() << "unexpected first line '" << line << "'; stderr:\n" << p.Stderr();
    return "";
  }
  return m[1];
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

}  // namespace
}  // namespace aeropilot::eval
