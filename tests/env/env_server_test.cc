// The server around the service: grpc.health.v1 (SERVING, NOT_SERVING at
// shutdown), server reflection, and the aeropilot-env-server binary (port 0
// and the "listening on" line, flags, config file, SIGTERM -> exit 0).
#include <signal.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <set>

#include <grpcpp/generic/generic_stub.h>

#include "grpc/health/v1/health.grpc.pb.h"
#include "tests/env/env_test_util.h"
#include "tests/env/server_process.h"

namespace aeropilot::env::testing {
namespace {

using HealthStatus = grpc::health::v1::HealthCheckResponse;

// -1 if the call failed, else the ServingStatus.
int CheckHealth(const std::shared_ptr<grpc::Channel>& channel, const std::string& service) {
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  HealthStatus resp;
  if (!stub->Check(&ctx, req, &resp).ok()) return -1;
  return resp.status();
}

TEST(EnvHealth, ServingUntilShutdown) {
  TestServer t;
  EXPECT_EQ(CheckHealth(t.channel(), ""), HealthStatus::SERVING);
  EXPECT_EQ(CheckHealth(t.channel(), "aeropilot.v1.EnvService"), HealthStatus::SERVING);
  t.server().SetServing(false);  // what the binary does first on SIGTERM
  EXPECT_EQ(CheckHealth(t.channel(), ""), HealthStatus::NOT_SERVING);
  EXPECT_EQ(CheckHealth(t.channel(), "aeropilot.v1.EnvService"), HealthStatus::NOT_SERVING);
  EXPECT_TRUE(t.Serving());  // draining: calls are still answered
  t.server().Shutdown(std::chrono::milliseconds(100));
  t.server().Wait();
  EXPECT_EQ(CheckHealth(t.channel(), ""), -1);
}

TEST(EnvHealth, ShutdownDrainsAnOpenStream) {
  TestServer t;
  auto s = std::make_unique<SessionClient>(t.stub());
  s->ResetIds(NewEpisodes(10));
  std::thread stopper([&] {
    t.server().Shutdown(std::chrono::milliseconds(200));
    t.server().Wait();
  });
  // The open stream is cancelled at the deadline and its episodes freed.
  stopper.join();
  EXPECT_EQ(t.core().live_episodes(), 0u);
  s.reset();
}

TEST(EnvReflection, ListsTheEnvService) {
  TestServer t;
  grpc::GenericStub generic(t.channel());
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  void* tag = nullptr;
  bool ok = false;
  auto call = generic.PrepareCall(
      &ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  // ServerReflectionRequest { list_services = "" } : field 7, length 0.
  const std::string bytes("\x3a\x00", 2);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  call->Write(request, reinterpret_cast<void*>(2));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  grpc::ByteBuffer response;
  call->Read(&response, reinterpret_cast<void*>(3));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string text;
  for (const auto& s : slices) text.append(reinterpret_cast<const char*>(s.begin()), s.size());
  EXPECT_NE(text.find("aeropilot.v1.EnvService"), std::string::npos);
  EXPECT_NE(text.find("grpc.health.v1.Health"), std::string::npos);
  call->WritesDone(reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(5)) {
  }
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
}

// The binary, started with a pipe on its stdout.
class ServerProcess : public ::aeropilot::testing::ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> args)
      : ::aeropilot::testing::ServerProcess("aeropilot-env-server", std::move(args)) {}
};

// The binary's whole first stdout line.
std::string ListeningAddress(ServerProcess& p) {
  return p.ListeningAddress(std::regex("^listening on (127\\.0\\.0\\.1:[0-9]+)$"));
}

TEST(EnvServerBinary, PortZeroServesAndSigtermDrainsThenExitsZero) {
  // A short grace: an idle client only notices the server's GOAWAY at its
  // next poll, so the shutdown would otherwise take the whole default 5 s.
  ServerProcess p({"--address", "127.0.0.1:0", "--drain-s", "0.6", "--log-level", "warn",
                   "--shutdown-grace-s", "0.5",
                   "--max-batch", "77", "--server-id", "bin-test"});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  // The port printed is the one it listens on, and the only one.
  EXPECT_EQ(p.ListeningPorts(), std::set<int>{std::stoi(address.substr(address.rfind(':') + 1))});
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::EnvService::NewStub(channel);
  {
    grpc::ClientContext ctx;
    v1::GetSpecResponse spec;
    ASSERT_TRUE(stub->GetSpec(&ctx, {}, &spec).ok());
    EXPECT_EQ(spec.limits().max_batch(), 77u);
  }
  const auto ids = ResetOk(*stub, NewEpisodes(3));
  EXPECT_EQ(StepOk(*stub, StepAll(ids)).results_size(), 3);
  {
    grpc::ClientContext ctx;
    v1::StatsResponse st;
    ASSERT_TRUE(stub->Stats(&ctx, {}, &st).ok());
    EXPECT_EQ(st.server_id(), "bin-test");
  }
  EXPECT_EQ(CheckHealth(channel, ""), HealthStatus::SERVING);
  p.Signal(SIGTERM);
  EXPECT_TRUE(Eventually([&] { return CheckHealth(channel, "") == HealthStatus::NOT_SERVING; },
                         std::chrono::milliseconds(500)));
  EXPECT_EQ(p.Wait(), 0);
}

TEST(EnvServerBinary, ConfigFileAndSigint) {
  const std::string path = ::testing::TempDir() + "/env_server_test.toml";
  {
    std::ofstream f(path);
    f << "address = \"127.0.0.1:0\"\n"
      << "max-episodes = 100\n"
      << "max-episodes-per-session = 10\n"
      << "idle-expiry-s = 12.5\n"
      << "max-request-substeps = 50000\n"
      << "session-idle-timeout-s = 90\n"
      << "session-reclaim-idle-s = 7.5\n"
      << "log-level = \"error\"\n"
      << "shutdown-grace-s = 0.2\n";
  }
  ServerProcess p({"--config", path});
  const std::string address = ListeningAddress(p);
  ASSERT_FALSE(address.empty());
  auto stub = v1::EnvService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  v1::GetSpecResponse spec;
  ASSERT_TRUE(stub->GetSpec(&ctx, {}, &spec).ok());
  EXPECT_EQ(spec.limits().max_episodes_per_server(), 100u);
  EXPECT_EQ(spec.limits().max_episodes_per_session(), 10u);
  EXPECT_EQ(spec.limits().idle_expiry_s(), 12.5);
  EXPECT_EQ(spec.limits().max_request_substeps(), 50000u);
  EXPECT_EQ(spec.limits().session_idle_timeout_s(), 90.0);
  EXPECT_EQ(spec.limits().session_reclaim_idle_s(), 7.5);
  p.Signal(SIGINT);
  EXPECT_EQ(p.Wait(), 0);
  std::remove(path.c_str());
}

TEST(EnvServerBinary, BadSettingsExitNonZero) {
  {
    ServerProcess p({"--max-batch", "0", "--address", "127.0.0.1:0", "--log-level", "off"});
    EXPECT_EQ(p.Line(), "");
    EXPECT_NE(p.Wait(), 0);
  }
  {
    ServerProcess p({"--no-such-flag"});
    EXPECT_NE(p.Wait(), 0);
  }
  {  // a Unix socket has no port for --port to override: refused, not ignored
    ServerProcess p({"--address", "unix:/tmp/aeropilot-port-test.sock", "--port", "5"});
    EXPECT_EQ(p.Line(), "");
    EXPECT_EQ(p.Wait(), 1);
    EXPECT_NE(p.Stderr().find("port: --address unix:/tmp/aeropilot-port-test.sock is a Unix socket"),
              std::string::npos)
        << p.Stderr();
  }
}

TEST(EnvServerBinary, SecondServerOnATakenPortExitsNonZeroNamingTheAddress) {
  ServerProcess first({"--address", "127.0.0.1:0", "--log-level", "warn",
                       "--shutdown-grace-s", "0.5"});
  const std::string address = ListeningAddress(first);
  ASSERT_FALSE(address.empty());
  // With gRPC's default (SO_REUSEPORT) the second would share the port and serve.
  ServerProcess second({"--address", address, "--log-level", "warn"});
  EXPECT_EQ(second.Line(), "");  // never "listening on ..."
  EXPECT_EQ(second.Wait(), 1);
  EXPECT_NE(second.Stderr().find("cannot listen on " + address), std::string::npos)
      << second.Stderr();
  // The first one still serves, alone.
  auto stub = v1::EnvService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetSpecResponse spec;
  EXPECT_TRUE(stub->GetSpec(&ctx, {}, &spec).ok());
  first.Signal(SIGTERM);
  EXPECT_EQ(first.Wait(), 0);
}

}  // namespace
}  // namespace aeropilot::env::testing
