// EnvSession streams to a target with several addresses spread evenly over
// them (one shared round_robin channel), as the trainer's workers must over
// the replicas behind dns:///env-server:50051 in deploy/. Here the target is
// gRPC's ipv4: list of three in-process servers on loopback.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "server/env/env_server.h"
#include "trainer/env_session.h"

namespace {

using aeropilot::env::EnvServer;
using aeropilot::env::EnvServerConfig;
using aeropilot::trainer::EnvSession;

std::unique_ptr<EnvServer> StartServer(const std::string& id) {
  EnvServerConfig config;
  config.address = "127.0.0.1:0";
  config.threads = 1;
  config.server_id = id;
  auto server = std::make_unique<EnvServer>(config);
  const absl::Status started = server->Start();
  EXPECT_TRUE(started.ok()) << started;
  return server;
}

// One new episode on the session's stream.
void CreateEpisode(EnvSession& session) {
  aeropilot::v1::SessionRequest request;
  request.mutable_reset()->add_episodes()->mutable_options()->set_seed(7);
  aeropilot::v1::SessionResponse response;
  const absl::Status s = session.Call(&request, &response);
  ASSERT_TRUE(s.ok()) << s;
  ASSERT_EQ(response.reset().episodes_size(), 1);
}

TEST(EnvSessionSpread, StreamsToAMultiAddressTargetAreSpreadEvenly) {
  std::vector<std::unique_ptr<EnvServer>> servers;
  std::string target = "ipv4:";
  for (int i = 0; i < 3; ++i) {
    servers.push_back(StartServer("replica-" + std::to_string(i)));
    target += (i ? "," : "") + std::string("127.0.0.1:") + std::to_string(servers.back()->port());
  }

  // Like the trainer: every worker's stream opened back to back, then used.
  std::vector<std::unique_ptr<EnvSession>> sessions;
  for (int i = 0; i < 6; ++i) {
    sessions.push_back(std::make_unique<EnvSession>(target));
    ASSERT_TRUE(sessions.back()->Open(std::chrono::seconds(5)).ok());
  }
  for (auto& session : sessions) CreateEpisode(*session);

  std::vector<uint64_t> created;
  for (auto& server : servers) {
    auto stub = aeropilot::v1::EnvService::NewStub(
        grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials()));
    grpc::ClientContext context;
    aeropilot::v1::StatsResponse stats;
    ASSERT_TRUE(stub->Stats(&context, {}, &stats).ok());
    created.push_back(stats.episodes_created());
  }
  // Every replica serves; with round_robin over a shared channel the six
  // streams land two per replica (a channel per session piles them up).
  for (size_t i = 0; i < created.size(); ++i) {
    EXPECT_GE(created[i], 1u) << "replica " << i << " served no stream";
  }
  EXPECT_EQ(created[0] + created[1] + created[2], 6u);
  EXPECT_LE(*std::max_element(created.begin(), created.end()), 3u)
      << created[0] << "/" << created[1] << "/" << created[2];

  for (auto& s : sessions) s->Close();
}

TEST(EnvSessionSpread, ASessionReopensAfterTheOthersClosed) {
  auto server = StartServer("only");
  EnvSession a(server->address()), b(server->address());
  ASSERT_TRUE(a.Open(std::chrono::seconds(5)).ok());
  CreateEpisode(a);
  a.Close();
  // The shared channel went away with its last holder; a fresh one connects.
  ASSERT_TRUE(b.Open(std::chrono::seconds(5)).ok());
  CreateEpisode(b);
  ASSERT_TRUE(a.Open(std::chrono::seconds(5)).ok());
  CreateEpisode(a);
}

}  // namespace
