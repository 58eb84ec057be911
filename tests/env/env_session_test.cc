// The Session stream: ordering and request ids, pipelining, in-band errors,
// ownership (only the creating stream can use its episodes) and freeing at
// stream end, also when the client cancels or vanishes.
#include <set>
#include <thread>

#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"
#include "tests/env/env_test_util.h"

namespace aeropilot::env::testing {
namespace {

TEST(EnvSession, AnswersEveryKindInOrderWithRequestIds) {
  TestServer t;
  SessionClient s(t.stub());
  v1::SessionRequest spec;
  spec.mutable_spec();
  const auto sp = s.Call(spec);
  ASSERT_TRUE(sp.has_spec());
  EXPECT_EQ(sp.spec().dt(), 0.01);

  const auto ids = s.ResetIds(NewEpisodes(4, Options(1)));
  ASSERT_EQ(ids.size(), 4u);
  const auto st = s.Step(StepAll(ids));
  ASSERT_TRUE(st.has_step());
  ASSERT_EQ(st.step().results_size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(st.step().results(i).episode_id(), ids[i]);
  const auto cl = s.Close({ids[0], ids[1]});
  ASSERT_TRUE(cl.has_close());
  EXPECT_EQ(cl.close().closed(), 2u);
  EXPECT_EQ(t.Stats().live_episodes(), 2u);
  EXPECT_TRUE(s.End().ok());
  EXPECT_EQ(t.Stats().live_episodes(), 0u);
}

TEST(EnvSession, PipelinedRequestsAreAnsweredInOrder) {
  TestServer t;
  SessionClient s(t.stub());
  const auto ids = s.ResetIds(NewEpisodes(16, Options(4)));
  // Send 100 steps before reading anything; ids deliberately not monotone.
  constexpr int kN = 100;
  std::thread writer([&] {
    for (int k = 0; k < kN; ++k) {
      v1::SessionRequest r;
      r.set_request_id(1000 + (k * 37) % kN);
      *r.mutable_step() = StepAll(ids);
      ASSERT_TRUE(s.Send(r));
    }
  });
  for (int k = 0; k < kN; ++k) {
    v1::SessionResponse r;
    ASSERT_TRUE(s.Receive(&r));
    EXPECT_EQ(r.request_id(), 1000u + (k * 37) % kN);
    ASSERT_TRUE(r.has_step()) << r.error().message();
    EXPECT_EQ(r.step().results(0).state().step(), static_cast<uint32_t>(k + 1));
  }
  writer.join();
  EXPECT_TRUE(s.End().ok());
}

TEST(EnvSession, AnErrorIsAnsweredInBandAndTheStreamLivesOn) {
  TestServer t;
  SessionClient s(t.stub());
  const auto ids = s.ResetIds(NewEpisodes(2, Options(6)));
  v1::StepRequest bad = StepAll(ids);
  bad.mutable_steps(1)->add_action(1.0);  // 5 gains
  const auto e = s.Step(bad);
  ASSERT_TRUE(e.has_error());
  EXPECT_EQ(e.error().code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_NE(e.error().message().find("steps[1].action"), std::string::npos)
      << e.error().message();
  v1::SessionRequest empty;  // no kind
  const auto k = s.Call(empty);
  ASSERT_TRUE(k.has_error());
  EXPECT_EQ(k.error().code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_NE(k.error().message().find("kind"), std::string::npos);
  // Nothing was stepped by the bad request; the stream still works.
  const auto ok = s.Step(StepAll(ids));
  ASSERT_TRUE(ok.has_step());
  EXPECT_EQ(ok.step().results(0).state().step(), 1u);
  EXPECT_EQ(ok.step().results(1).state().step(), 1u);
  EXPECT_TRUE(s.End().ok());
}

TEST(EnvSession, EpisodesBelongToTheirStream) {
  TestServer t;
  SessionClient a(t.stub());
  SessionClient b(t.stub());
  const auto ia = a.ResetIds(NewEpisodes(2, Options(8)));
  const auto unary = ResetOk(t.stub(), NewEpisodes(1, Options(8)));

  // Another stream cannot step, reset or close them.
  const auto eb = b.Step(StepAll({ia[0]}));
  ASSERT_TRUE(eb.has_error());
  EXPECT_EQ(eb.error().code(), static_cast<int>(grpc::StatusCode::NOT_FOUND));
  EXPECT_NE(eb.error().message().find("not owned by this Session"), std::string::npos)
      << eb.error().message();
  v1::ResetRequest re;
  re.add_episodes()->set_episode_id(ia[1]);
  EXPECT_EQ(b.Reset(re).error().code(), static_cast<int>(grpc::StatusCode::NOT_FOUND));
  EXPECT_EQ(b.Close({ia[0]}).close().closed(), 0u);
  // Nor can the unary RPCs; and a stream cannot use unary episodes.
  const grpc::Status us = StepStatus(t.stub(), StepAll({ia[0]}));
  EXPECT_EQ(us.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(us.error_message().find("belongs to a Session stream"), std::string::npos);
  {
    grpc::ClientContext ctx;
    v1::CloseRequest c;
    c.add_episode_ids(ia[0]);
    v1::CloseResponse r;
    ASSERT_TRUE(t.stub().Close(&ctx, c, &r).ok());
    EXPECT_EQ(r.closed(), 0u);
  }
  EXPECT_EQ(a.Step(StepAll(unary)).error().code(),
            static_cast<int>(grpc::StatusCode::NOT_FOUND));
  // None of that touched them.
  const auto ra = a.Step(StepAll(ia));
  ASSERT_TRUE(ra.has_step());
  EXPECT_EQ(ra.step().results(0).state().step(), 1u);
  EXPECT_EQ(ra.step().results(1).state().step(), 1u);
  EXPECT_EQ(t.Stats().live_episodes(), 3u);

  // Stream a ends: its episodes are freed, the others stay.
  EXPECT_TRUE(a.End().ok());
  EXPECT_EQ(t.Stats().live_episodes(), 1u);
  const grpc::Status gone = StepStatus(t.stub(), StepAll({ia[0]}));
  EXPECT_EQ(gone.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(gone.error_message().find("ended with the Session stream"), std::string::npos)
      << gone.error_message();
  EXPECT_EQ(b.Step(StepAll({ia[1]})).error().code(),
            static_cast<int>(grpc::StatusCode::NOT_FOUND));
  EXPECT_EQ(StepOk(t.stub(), StepAll(unary)).results(0).state().step(), 1u);
  EXPECT_TRUE(b.End().ok());
}

TEST(EnvSession, CancelledStreamFreesItsEpisodes) {
  TestServer t;
  auto s = std::make_unique<SessionClient>(t.stub());
  s->ResetIds(NewEpisodes(100));
  EXPECT_EQ(t.Stats().live_episodes(), 100u);
  s->Cancel();
  EXPECT_TRUE(Eventually([&] { return t.Stats().live_episodes() == 0; }));
  EXPECT_TRUE(Eventually([&] { return t.Stats().live_sessions() == 0; }));
  s.reset();
  EXPECT_TRUE(t.Serving());
}

TEST(EnvSession, VanishedClientFreesItsEpisodes) {
  TestServer t;
  {
    // A client whose channel goes away mid-stream with requests in flight
    // (no WritesDone, no Finish).
    auto channel = t.NewChannel();
    auto stub = v1::EnvService::NewStub(channel);
    auto* ctx = new grpc::ClientContext;
    auto stream = stub->Session(ctx);
    v1::SessionRequest r;
    r.set_request_id(1);
    *r.mutable_reset() = NewEpisodes(50);
    ASSERT_TRUE(stream->Write(r));
    v1::SessionResponse resp;
    ASSERT_TRUE(stream->Read(&resp));
    const auto ids = Ids(resp.reset());
    for (int k = 0; k < 20; ++k) {
      v1::SessionRequest st;
      *st.mutable_step() = StepAll(ids);
      stream->Write(st);
    }
    EXPECT_GE(t.Stats().live_episodes(), 50u);
    ctx->TryCancel();
    stream->Finish().IgnoreError();
    stream.reset();
    delete ctx;
  }
  EXPECT_TRUE(Eventually([&] { return t.Stats().live_episodes() == 0; }));
  EXPECT_TRUE(t.Serving());
}

TEST(EnvSession, PerStreamStateIsIsolatedAcrossConcurrentStreams) {
  TestServer t;
  constexpr int kStreams = 6, kEpisodes = 64, kSteps = 50;
  std::vector<std::thread> threads;
  std::vector<v1::StepResponse> last(kStreams);
  for (int i = 0; i < kStreams; ++i) {
    threads.emplace_back([&, i] {
      auto stub = v1::EnvService::NewStub(t.NewChannel());
      SessionClient s(*stub);
      const auto ids = s.ResetIds(NewEpisodes(kEpisodes, Options(99)));
      for (int k = 0; k < kSteps; ++k) {
        auto r = s.Step(StepAll(ids));
        ASSERT_TRUE(r.has_step()) << r.error().message();
        last[i] = r.step();
      }
      EXPECT_TRUE(s.End().ok());
    });
  }
  for (auto& th : threads) th.join();
  for (int i = 1; i < kStreams; ++i) {
    for (int j = 0; j < kEpisodes; ++j) ExpectSameResult(last[0].results(j), last[i].results(j));
  }
  EXPECT_EQ(t.Stats().live_episodes(), 0u);
  EXPECT_EQ(t.Stats().sessions_opened(), static_cast<uint64_t>(kStreams));
}

TEST(EnvSession, StepThroughStreamEqualsInProcess) {
  TestServer t;
  SessionClient s(t.stub());
  v1::EpisodeOptions o = Options(31);
  o.set_action_mode(v1::ACTION_MODE_FIN);
  const auto ids = s.ResetIds(NewEpisodes(1, o));
  const auto converted = protocol::ToEpisodeRequest(o);
  ASSERT_TRUE(converted.ok()) << converted.status();
  const sim::EpisodeRequest& er = *converted;
  sim::Episode local;
  local.Reset(sim::ResolveEpisodeConfig(er, 0));
  for (int k = 0; k < 100; ++k) {
    const std::vector<double> a = {-0.05 + 0.001 * k};
    const auto r = s.Step(StepAll(ids, a));
    ASSERT_TRUE(r.has_step());
    const auto outcome = local.Step(a);
    v1::EpisodeResult want;
    protocol::FillResult(ids[0], local, outcome, &want);
    ExpectSameResult(r.step().results(0), want);
  }
  EXPECT_TRUE(s.End().ok());
}

// Messages over the inline budget are answered from a runner thread (the
// fair scheduler): pipelined heavy and light messages still come back in
// order, with the same results as stepping in process.
TEST(EnvSession, HeavyMessagesAnsweredFromRunnersStayInOrderAndExact) {
  EnvServerConfig config = TestConfig();
  config.inline_substeps = 64;  // 40 episodes x 20 substeps: a heavy step
  config.slice_substeps = 100;  // several slices per step
  TestServer t(config);
  SessionClient s(t.stub());
  v1::EpisodeOptions o = Options(5);
  o.set_substeps(20);
  const auto ids = s.ResetIds(NewEpisodes(40, o));  // 40 x 8: a heavy reset too
  ASSERT_EQ(ids.size(), 40u);
  const auto converted = protocol::ToEpisodeRequest(o);
  ASSERT_TRUE(converted.ok()) << converted.status();
  std::vector<sim::Episode> local(ids.size());
  for (auto& e : local) e.Reset(sim::ResolveEpisodeConfig(*converted, 0));
  constexpr int kSteps = 6;
  for (int k = 0; k < kSteps; ++k) {
    v1::SessionRequest heavy;
    heavy.set_request_id(100 + 2 * k);
    *heavy.mutable_step() = StepAll(ids);
    ASSERT_TRUE(s.Send(heavy));
    v1::SessionRequest light;
    light.set_request_id(101 + 2 * k);
    light.mutable_spec();
    ASSERT_TRUE(s.Send(light));
  }
  for (int k = 0; k < kSteps; ++k) {
    v1::SessionResponse r;
    ASSERT_TRUE(s.Receive(&r));
    ASSERT_EQ(r.request_id(), static_cast<uint64_t>(100 + 2 * k));
    ASSERT_TRUE(r.has_step()) << r.error().message();
    ASSERT_EQ(r.step().results_size(), 40);
    for (size_t i = 0; i < local.size(); ++i) {
      const auto outcome = local[i].Step(kGoodGains());
      v1::EpisodeResult want;
      protocol::FillResult(ids[i], local[i], outcome, &want);
      ExpectSameResult(r.step().results(static_cast<int>(i)), want);
    }
    ASSERT_TRUE(s.Receive(&r));
    EXPECT_EQ(r.request_id(), static_cast<uint64_t>(101 + 2 * k));
    EXPECT_TRUE(r.has_spec());
  }
  EXPECT_TRUE(s.End().ok());
  EXPECT_EQ(t.core().live_episodes(), 0u);
}

// A request over max_request_substeps is refused in-band, naming the limit,
// with nothing stepped.
TEST(EnvSession, WorkOverTheRequestLimitIsRefusedNamingIt) {
  EnvServerConfig config = TestConfig();
  config.limits.max_request_substeps = 1000;
  TestServer t(config);
  SessionClient s(t.stub());
  v1::EpisodeOptions o = Options(9);
  o.set_substeps(100);
  const auto ids = s.ResetIds(NewEpisodes(11, o));
  const auto refused = s.Step(StepAll(ids));
  ASSERT_TRUE(refused.has_error());
  EXPECT_EQ(refused.error().code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error().message().find("work of 1100 substeps"), std::string::npos)
      << refused.error().message();
  EXPECT_NE(refused.error().message().find("max-request-substeps of 1000"), std::string::npos);
  const std::vector<uint64_t> ten(ids.begin(), ids.begin() + 10);
  const auto ok = s.Step(StepAll(ten));
  ASSERT_TRUE(ok.has_step()) << ok.error().message();
  for (const auto& r : ok.step().results()) EXPECT_EQ(r.state().step(), 1u);  // the refused one did nothing
  EXPECT_TRUE(s.End().ok());
}

}  // namespace
}  // namespace aeropilot::env::testing
