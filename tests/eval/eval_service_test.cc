// EvalService in-process on a loopback port: results, bad input statuses,
// cancellation and deadlines stopping the work, checkpoints.
#include <chrono>
#include <fstream>
#include <iterator>
#include <random>
#include <memory>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "server/eval/eval_service.h"
#include "server/eval/gain_policy.h"
#include "nn/policy.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

const std::string kTable =
    std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv";

class EvalServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    EvalServiceOptions o;
    o.baseline = LoadBaselinePolicy(kTable).value();
    o.max_trajectories = 50;
    service_ = std::make_unique<EvalServiceImpl>(o);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service_.get());
    server_ = b.BuildAndStart();
    ASSERT_NE(port, 0);
    stub_ = v1::EvalService::NewStub(grpc::CreateChannel(
        "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  // Reads a stream to its end: the final result (if any), progress count, status.
  template <typename Resp, typename Reader>
  grpc::Status Drain(Reader& reader, Resp* last, int* progress = nullptr) {
    Resp r;
    int n = 0;
    while (reader->Read(&r)) {
      if (r.has_progress()) {
        ++n;
      } else {
        *last = r;
      }
    }
    if (progress) *progress = n;
    return reader->Finish();
  }

  grpc::Status Evaluate(const v1::EvaluateRequest& req, v1::EvaluateResponse* out) {
    grpc::ClientContext ctx;
    auto reader = stub_->Evaluate(&ctx, req);
    return Drain(reader, out);
  }
  grpc::Status Margins(const v1::MarginsRequest& req, v1::MarginsResponse* out) {
    grpc::ClientContext ctx;
    auto reader = stub_->Margins(&ctx, req);
    return Drain(reader, out);
  }
  grpc::Status Robustness(const v1::RobustnessRequest& req, v1::RobustnessResponse* out) {
    grpc::ClientContext ctx;
    auto reader = stub_->Robustness(&ctx, req);
    return Drain(reader, out);
  }

  std::unique_ptr<EvalServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::EvalService::Stub> stub_;
};

v1::Policy Gains(double kdc, double ka, double ki, double kg) {
  v1::Policy p;
  auto* g = p.mutable_constant_gains();
  g->set_k_dc(kdc);
  g->set_k_a(ka);
  g->set_k_i(ki);
  g->set_k_g(kg);
  return p;
}

v1::Policy Baseline() {
  v1::Policy p;
  p.mutable_baseline();
  return p;
}

TEST_F(EvalServiceTest, EvaluateSummarisesAndReturnsTrajectories) {
  v1::EvaluateRequest req;
  *req.mutable_policy() = Baseline();
  req.set_count(8);
  req.set_seed(3);
  req.set_include_trajectories(true);
  v1::EvaluateResponse resp;
  ASSERT_TRUE(Evaluate(req, &resp).ok());
  const auto& r = resp.result();
  EXPECT_EQ(r.policy_name(), "baseline");
  EXPECT_EQ(r.summary().episodes(), 8u);
  EXPECT_EQ(r.summary().metrics_size(), 9);
  EXPECT_EQ(r.decision_interval(), 1u);
  EXPECT_EQ(r.default_alpha_limit_deg(), 90.0);
  ASSERT_EQ(r.episodes_size(), 8);
  int flown_to_the_end = 0;
  for (const auto& e : r.episodes()) {
    if (e.metrics().terminated()) {
      // Ended by the sim (|alpha| past the default 90 deg): the gains of the
      // last step are there, the state it diverged into is not.
      EXPECT_FALSE(e.metrics().stable());
      EXPECT_EQ(e.trajectory().states_size(), e.trajectory().gains_size());
      EXPECT_LT(e.trajectory().states_size(), 201);
    } else {
      ++flown_to_the_end;
      EXPECT_EQ(e.trajectory().states_size(), 201);
      EXPECT_EQ(e.trajectory().gains_size(), 200);
    }
  }
  EXPECT_GE(flown_to_the_end, 6);
  EXPECT_TRUE(r.episodes(0).options().has_alpha0_deg());
  // Same seed, same episodes.
  v1::EvaluateResponse again;
  ASSERT_TRUE(Evaluate(req, &again).ok());
  EXPECT_EQ(again.result().summary().median_return(), r.summary().median_return());
  EXPECT_EQ(again.result().episodes(5).options().h0_m(), r.episodes(5).options().h0_m());
}

TEST_F(EvalServiceTest, ExplicitScenariosWithDefaults) {
  v1::EvaluateRequest req;
  *req.mutable_policy() = Gains(1.2, 0.01, 5, -0.25);
  auto* s = req.add_scenarios();
  s->set_alpha0_deg(0);
  s->set_mach0(3);
  s->set_h0_m(10000);
  req.mutable_defaults()->set_substeps(10);
  req.set_include_episodes(true);
  v1::EvaluateResponse resp;
  ASSERT_TRUE(Evaluate(req, &resp).ok());
  ASSERT_EQ(resp.result().episodes_size(), 1);
  EXPECT_EQ(resp.result().episodes(0).options().substeps(), 10u);
  // Reference case pub01 (same start and gains; its 5-vs-10-substep
  // difference is 4e-6 relative): return -3.1035204428480503.
  EXPECT_NEAR(resp.result().episodes(0).metrics().episode_return(), -3.1035204428480503, 3e-4);
}

TEST_F(EvalServiceTest, RobustnessIsDeterministicBySeed) {
  v1::RobustnessRequest req;
  *req.mutable_policy() = Gains(1.2, 0.01, 5, -0.25);
  req.set_samples(16);
  req.set_seed(42);
  req.set_include_samples(true);
  v1::RobustnessResponse a, b, c;
  ASSERT_TRUE(Robustness(req, &a).ok());
  ASSERT_TRUE(Robustness(req, &b).ok());
  req.set_seed(43);
  ASSERT_TRUE(Robustness(req, &c).ok());
  ASSERT_EQ(a.result().samples_size(), 16);
  EXPECT_DOUBLE_EQ(a.result().uncertainty(), 0.4);
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(a.result().samples(i).metrics().episode_return(),
              b.result().samples(i).metrics().episode_return());
    for (int j = 0; j < 9; ++j) {
      const double f = a.result().samples(i).aero_scale(j);
      EXPECT_EQ(f, b.result().samples(i).aero_scale(j));
      EXPECT_GE(f, 0.6);
      EXPECT_LE(f, 1.4);
    }
  }
  EXPECT_NE(a.result().samples(0).aero_scale(0), c.result().samples(0).aero_scale(0));
  // The default scenario: SPEC's robustness case.
  EXPECT_EQ(a.result().samples(0).options().h0_m(), 10000.0);
  EXPECT_EQ(a.result().samples(0).options().mach0(), 3.0);
}

TEST_F(EvalServiceTest, BadInputNamesTheField) {
  struct Case {
    std::function<void(v1::EvaluateRequest*)> edit;
    std::string message_start;
    grpc::StatusCode code = grpc::StatusCode::INVALID_ARGUMENT;
  };
  const std::vector<Case> cases = {
      {[](auto* r) { r->clear_policy(); }, "policy: set one of"},
      {[](auto* r) { *r->mutable_policy() = Gains(1, NAN, 1, -1); },
       "policy.constant_gains.k_a: must be finite"},
      {[](auto* r) {
         auto* t = r->mutable_policy()->mutable_gain_table();
         t->add_abs_alpha_deg(0);
         t->add_mach(3);
         t->add_h_m(6000);
       },
       "policy.gain_table.gains: has 0 entries, the grid needs 1"},
      {[](auto* r) { r->mutable_policy()->set_checkpoint("not a checkpoint"); },
       "policy.checkpoint: "},
      {[](auto* r) { r->mutable_policy()->set_checkpoint_path("/etc/passwd"); },
       "policy.checkpoint_path: reading files is disabled"},
      {[](auto* r) {
         r->set_count(0);
         r->add_scenarios()->set_substeps(0);
       }, "scenarios[0].substeps: 0 is outside"},
      {[](auto* r) {
         r->set_count(0);
         r->add_scenarios()->set_mach0(9);
       }, "scenarios[0].mach0: 9 is outside"},
      {[](auto* r) {
         r->set_count(0);
         r->add_scenarios()->add_aero_scale(1.0);
       },
       "scenarios[0].aero_scale: 1 factors given, expected 0 or 9"},
      {[](auto* r) {
         r->set_count(0);
         r->add_scenarios()->set_action_mode(v1::ACTION_MODE_FIN);
       },
       "scenarios[0].action_mode:"},
      {[](auto* r) { r->mutable_defaults()->set_command_mps2(0); },
       "defaults.command_mps2: must be nonzero"},
      {[](auto* r) { r->mutable_defaults()->set_alpha_limit_deg(200); },
       "defaults.alpha_limit_deg: 200 is outside [1, 180]"},
      {[](auto* r) {
         r->set_count(0);
         r->add_scenarios()->set_reward_floor(5);
       },
       "scenarios[0].reward_floor: 5 is outside"},
      {[](auto* r) { r->mutable_policy()->set_decision_interval(0); },
       "policy.decision_interval: 0 is outside [1, 1000]"},
      {[](auto* r) { r->set_count(1000000000); }, "count: 1000000000 episodes exceed",
       grpc::StatusCode::RESOURCE_EXHAUSTED},
      {[](auto* r) {
         r->set_count(100);
         r->set_include_trajectories(true);
       },
       "include_trajectories: at most 50", grpc::StatusCode::RESOURCE_EXHAUSTED},
  };
  for (const auto& c : cases) {
    v1::EvaluateRequest req;
    *req.mutable_policy() = Baseline();
    req.set_count(2);
    c.edit(&req);
    v1::EvaluateResponse resp;
    const grpc::Status st = Evaluate(req, &resp);
    EXPECT_EQ(st.error_code(), c.code) << c.message_start;
    EXPECT_EQ(st.error_message().rfind(c.message_start, 0), 0u)
        << st.error_message() << " vs " << c.message_start;
  }
  v1::RobustnessRequest rr;
  *rr.mutable_policy() = Baseline();
  rr.set_uncertainty(1.5);
  v1::RobustnessResponse rresp;
  grpc::Status st = Robustness(rr, &rresp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().rfind("uncertainty:", 0), 0u) << st.error_message();
  v1::MarginsRequest mr;
  *mr.mutable_policy() = Baseline();
  mr.add_heights_m(-5);
  v1::MarginsResponse mresp;
  st = Margins(mr, &mresp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(), "heights_m[0]: -5 is outside [6000, 14000]");
  mr.clear_heights_m();
  for (int i = 0; i < 17; ++i) mr.add_heights_m(8000);
  st = Margins(mr, &mresp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(st.error_message(), "heights_m: at most 16 heights");
  rr.set_uncertainty(0.4);
  rr.set_samples(1000000000);
  st = Robustness(rr, &rresp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(st.error_message().rfind("samples: 1000000000 exceed", 0), 0u) << st.error_message();
  mr.clear_heights_m();
  mr.set_substeps(0);
  st = Margins(mr, &mresp);
  EXPECT_EQ(st.error_message().rfind("substeps:", 0), 0u) << st.error_message();
}

TEST_F(EvalServiceTest, CancellationStopsTheWork) {
  v1::EvaluateRequest req;
  *req.mutable_policy() = Baseline();
  req.set_count(100000);  // ~30 s of work on two threads
  grpc::ClientContext ctx;
  auto reader = stub_->Evaluate(&ctx, req);
  v1::EvaluateResponse r;
  ASSERT_TRUE(reader->Read(&r));  // a first progress message
  EXPECT_TRUE(r.has_progress());
  const auto t0 = std::chrono::steady_clock::now();
  ctx.TryCancel();
  while (reader->Read(&r)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  // The server is free again quickly: a small request completes at once.
  v1::EvaluateRequest small;
  *small.mutable_policy() = Baseline();
  small.set_count(2);
  v1::EvaluateResponse resp;
  EXPECT_TRUE(Evaluate(small, &resp).ok());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

TEST_F(EvalServiceTest, DeadlineStopsTheWork) {
  v1::RobustnessRequest req;
  *req.mutable_policy() = Baseline();
  req.set_samples(100000);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  auto reader = stub_->Robustness(&ctx, req);
  v1::RobustnessResponse r;
  int progress = 0;
  const grpc::Status st = Drain(reader, &r, &progress);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_FALSE(r.has_result());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0);
}

TEST_F(EvalServiceTest, MarginsOfTheBaselinePassWithResponses) {
  v1::MarginsRequest req;
  *req.mutable_policy() = Baseline();
  req.set_include_responses(true);
  v1::MarginsResponse resp;
  ASSERT_TRUE(Margins(req, &resp).ok());
  ASSERT_EQ(resp.result().heights_size(), 3);
  for (const auto& h : resp.result().heights()) {
    EXPECT_TRUE(h.gm_pass()) << h.height_m();
    EXPECT_TRUE(h.pm_pass()) << h.height_m();
    EXPECT_TRUE(h.pm_reliable()) << h.pm_unreliable_reason();
    EXPECT_EQ(h.pm_verdict_basis(), "nonlinear");
    EXPECT_FALSE(h.oscillation_measured_on().empty());
    EXPECT_TRUE(h.linear().closed_loop_stable());
    EXPECT_EQ(h.nominal_response().t_size(), 301);
    EXPECT_GT(h.delay_response().t_size(), 10);
  }
  EXPECT_EQ(resp.result().heights(0).height_m(), 6000);
}

// A gains-mode actor; `random_weights` makes its gains vary with the state.
nn::Policy GainsActor(int decision_interval, bool random_weights) {
  nn::Mlp actor({3, 8, 4}, nn::OutputActivation::kTanh);
  if (random_weights) {
    std::mt19937_64 rng(7);
    actor.Initialise(rng, 0.3);
  }
  return nn::Policy::Create(nn::ObservationNormaliser::Create({0, 0, 0}, {0.349, 4, 14000}).value(),
                            actor, nn::ActionMap::SignAwareGains(), nn::ActionMode::kGains,
                            decision_interval)
      .value();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST_F(EvalServiceTest, CheckpointBytesAreAPolicy) {
  // An actor with zero weights outputs tanh(0) = 0: the sign-aware map's
  // midpoints (1.5, 0.025, 50, -1), the same as those constant gains.
  v1::EvaluateRequest req;
  req.mutable_policy()->set_checkpoint(GainsActor(1, false).ToBytes());
  req.mutable_policy()->set_name("zero-actor");
  req.set_count(4);
  req.set_seed(9);
  v1::EvaluateResponse a, b;
  ASSERT_TRUE(Evaluate(req, &a).ok());
  EXPECT_EQ(a.result().policy_name(), "zero-actor");
  *req.mutable_policy() = Gains(1.5, 0.025, 50, -1);
  ASSERT_TRUE(Evaluate(req, &b).ok());
  EXPECT_NEAR(a.result().summary().median_return(), b.result().summary().median_return(),
              1e-3 * std::abs(b.result().summary().median_return()));
  // A fin-mode actor is not a gain policy.
  const nn::Policy fin =
      nn::Policy::Create(nn::ObservationNormaliser::Identity(6),
                         nn::Mlp({6, 4, 1}, nn::OutputActivation::kTanh), nn::ActionMap::Fin(),
                         nn::ActionMode::kFin, 1)
          .value();
  req.mutable_policy()->set_checkpoint(fin.ToBytes());
  const grpc::Status st = Evaluate(req, &a);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().rfind("policy.checkpoint: actor is in action mode 'fin'", 0), 0u)
      << st.error_message();
}

// Gains[k] of a trajectory: equal within each block of `n` steps.
void ExpectHeldInBlocks(const v1::Trajectory& t, int n) {
  int changes_between_blocks = 0;
  for (int k = 1; k < t.gains_size(); ++k) {
    const bool same = t.gains(k).k_i() == t.gains(k - 1).k_i() &&
                      t.gains(k).k_g() == t.gains(k - 1).k_g();
    if (k % n != 0) {
      EXPECT_TRUE(same) << "step " << k << " of interval " << n;
    } else {
      changes_between_blocks += !same;
    }
  }
  EXPECT_GT(changes_between_blocks, t.gains_size() / n / 2) << "interval " << n;
}

TEST_F(EvalServiceTest, TheCheckpointsDecisionIntervalHoldsTheGainsUnlessTheRequestSetsOne) {
  v1::EvaluateRequest req;
  req.mutable_policy()->set_checkpoint(GainsActor(10, true).ToBytes());
  auto* s = req.add_scenarios();
  s->set_seed(1000000);
  req.set_include_trajectories(true);
  v1::EvaluateResponse held, every_step, by_five;
  ASSERT_TRUE(Evaluate(req, &held).ok());
  EXPECT_EQ(held.result().decision_interval(), 10u);
  ExpectHeldInBlocks(held.result().episodes(0).trajectory(), 10);

  req.mutable_policy()->set_decision_interval(1);
  ASSERT_TRUE(Evaluate(req, &every_step).ok());
  EXPECT_EQ(every_step.result().decision_interval(), 1u);
  const auto& g = every_step.result().episodes(0).trajectory().gains();
  EXPECT_NE(g[0].k_i(), g[1].k_i());  // asked at every step
  EXPECT_NE(every_step.result().summary().median_return(), held.result().summary().median_return());

  req.mutable_policy()->set_decision_interval(5);
  ASSERT_TRUE(Evaluate(req, &by_five).ok());
  EXPECT_EQ(by_five.result().decision_interval(), 5u);
  ExpectHeldInBlocks(by_five.result().episodes(0).trajectory(), 5);

  // Robustness and Margins honour and echo it too.
  v1::RobustnessRequest rr;
  rr.mutable_policy()->set_checkpoint(GainsActor(10, true).ToBytes());
  rr.set_samples(2);
  rr.set_include_trajectories(true);
  v1::RobustnessResponse rresp;
  ASSERT_TRUE(Robustness(rr, &rresp).ok());
  EXPECT_EQ(rresp.result().decision_interval(), 10u);
  ExpectHeldInBlocks(rresp.result().samples(0).trajectory(), 10);
  v1::MarginsRequest mr;
  mr.mutable_policy()->set_checkpoint(GainsActor(10, true).ToBytes());
  mr.add_heights_m(8000);
  mr.set_include_responses(true);
  v1::MarginsResponse mresp;
  ASSERT_TRUE(Margins(mr, &mresp).ok());
  EXPECT_EQ(mresp.result().decision_interval(), 10u);
  mr.mutable_policy()->set_decision_interval(1);
  v1::MarginsResponse mresp1;
  ASSERT_TRUE(Margins(mr, &mresp1).ok());
  EXPECT_EQ(mresp1.result().decision_interval(), 1u);
  // (This random actor's nominal margin trial diverges within two samples at
  // either interval, so the responses themselves cannot tell the intervals
  // apart; the echo is what this test checks for Margins.)
  EXPECT_GE(mresp1.result().heights(0).nominal_response().az_size(), 1);
}

TEST_F(EvalServiceTest, AVersionOneCheckpointRunsAtIntervalOne) {
  // The default recipe's seed-1 actor as committed before format version 2.
  for (const char* path : {"/tests/data/checkpoints/v1_gains_actor.apck"}) {
    v1::EvaluateRequest req;
    req.mutable_policy()->set_checkpoint(ReadFile(std::string(AEROPILOT_SOURCE_DIR) + path));
    req.set_count(1);
    req.set_include_trajectories(true);
    v1::EvaluateResponse resp;
    ASSERT_TRUE(Evaluate(req, &resp).ok()) << path;
    EXPECT_EQ(resp.result().decision_interval(), 1u) << path;
    const auto& g = resp.result().episodes(0).trajectory().gains();
    int changed = 0;
    for (int k = 1; k < g.size(); ++k) changed += g[k].k_i() != g[k - 1].k_i();
    EXPECT_GT(changed, g.size() / 2) << path;
  }
}

// The project's evaluation starts (docs/baselines.md): env seeds 1000000 + i
// resolved by the sim, ended by the trainer's divergence rule.
v1::EvaluateRequest ProjectStarts(const v1::Policy& policy, int count) {
  v1::EvaluateRequest req;
  *req.mutable_policy() = policy;
  auto* d = req.mutable_defaults();
  d->set_alpha_limit_deg(60);
  d->set_reward_floor(-10);
  d->set_diverged_step_reward(-10);
  for (int i = 0; i < count; ++i) req.add_scenarios()->set_seed(1000000 + i);
  req.set_include_episodes(true);
  return req;
}

// Returns of aeropilot-policy-eval (the evaluator EvalService replaced, at
// 7a3a9c5) on the same starts, through an env server:
//   aeropilot-policy-eval --target ENV --policy docs/data/policies/<file> (or --gains ...)
TEST_F(EvalServiceTest, ProjectStartsScoreAsTheRemovedPolicyEvaluatorDid) {
  // Constant gains: the same numbers to the last bits. They were measured
  // with the build of that time (-march=native, the compiler's default
  // contraction); the project's fixed level (x86-64-v3, -ffp-contract=off)
  // rounds a few operations differently, so equal within 1e-12 relative.
  auto same = [](double a, double b) { return std::abs(a - b) <= 1e-12 * std::abs(b); };
  v1::EvaluateResponse gains;
  ASSERT_TRUE(Evaluate(ProjectStarts(Gains(1.2, 0.01, 5, -0.25), 200), &gains).ok());
  const auto& g = gains.result();
  EXPECT_PRED2(same, g.summary().median_return(), -17.437666512747235);
  EXPECT_PRED2(same, g.episodes(0).metrics().episode_return(), -15.003559143397075);
  EXPECT_PRED2(same, g.episodes(3).metrics().episode_return(), -61.94456816631078);
  EXPECT_PRED2(same, g.episodes(22).metrics().episode_return(), -135.1400959561479);

  // Checkpoints: the actor's float32 forward pass runs on one observation
  // here and on a batch of episodes there, which rounds differently
  // (about 1e-7 relative in the returns).
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-6 * std::abs(b); };
  v1::Policy actor;
  actor.set_checkpoint(ReadFile(std::string(AEROPILOT_SOURCE_DIR) +
                                "/tests/data/checkpoints/v1_gains_actor.apck"));
  v1::EvaluateResponse learned;
  ASSERT_TRUE(Evaluate(ProjectStarts(actor, 200), &learned).ok());
  const auto& l = learned.result();
  EXPECT_TRUE(near(l.summary().median_return(), -12.567655031540735)) << l.summary().median_return();
  for (const auto& [i, ret] : std::vector<std::pair<int, double>>{
           {0, -6.492468000786684}, {1, -8.350639719308107}, {2, -3.7585295171024256},
           {22, -80.08547305673702}}) {
    EXPECT_TRUE(near(l.episodes(i).metrics().episode_return(), ret))
        << i << ": " << l.episodes(i).metrics().episode_return() << " vs " << ret;
    EXPECT_EQ(l.episodes(i).options().seed(), 1000000u + i);
  }

  // The literal paper recipe's actor (the removed evaluator's, format 1)
  // diverges on most starts: |alpha| past 60 deg charges -10 per step not
  // flown, every reward floored at -10.
  actor.set_checkpoint(ReadFile(std::string(AEROPILOT_SOURCE_DIR) +
                                "/tests/data/checkpoints/v1_paper_actor.apck"));
  v1::EvaluateResponse paper;
  ASSERT_TRUE(Evaluate(ProjectStarts(actor, 13), &paper).ok());
  const auto& e1 = paper.result().episodes(1).metrics();
  EXPECT_TRUE(e1.terminated());
  EXPECT_TRUE(near(e1.episode_return(), -1866.216521968229)) << e1.episode_return();
  EXPECT_EQ(paper.result().episodes(12).metrics().episode_return(), -2000.0);
  EXPECT_TRUE(paper.result().episodes(12).metrics().terminated());
  // The diverged ones are counted beside the metrics, not in them.
  uint32_t terminated = 0;
  double worst_flown = 0;
  for (const auto& e : paper.result().episodes()) {
    if (e.metrics().terminated()) {
      ++terminated;
    } else {
      worst_flown = std::min(worst_flown, e.metrics().episode_return());
    }
  }
  EXPECT_GT(terminated, 3u);
  EXPECT_EQ(paper.result().summary().diverged(), terminated);
  EXPECT_EQ(paper.result().summary().metrics(0).worst(), worst_flown);
}

TEST_F(EvalServiceTest, TheDivergenceOptionsEndTheEpisodeInTheSim) {
  // K_g of the wrong sign: alpha runs away. Without a limit of its own the
  // scenario gets the evaluator's 90 deg; a tighter one ends it sooner and
  // charges diverged_step_reward for every step not flown.
  v1::EvaluateRequest req;
  *req.mutable_policy() = Gains(1.2, 0.01, 5, 0.5);
  auto* s = req.add_scenarios();
  s->set_alpha0_deg(0);
  s->set_mach0(3);
  s->set_h0_m(10000);
  req.set_include_trajectories(true);
  v1::EvaluateResponse by_default, tight;
  ASSERT_TRUE(Evaluate(req, &by_default).ok());
  const auto& d = by_default.result().episodes(0);
  ASSERT_TRUE(d.metrics().terminated());
  EXPECT_FALSE(d.metrics().stable());
  EXPECT_GT(std::abs(d.trajectory().states(d.trajectory().states_size() - 1).alpha()),
            30.0 * sim::kDegToRad);
  s->set_alpha_limit_deg(30);
  s->set_diverged_step_reward(-1000);
  ASSERT_TRUE(Evaluate(req, &tight).ok());
  const auto& t = tight.result().episodes(0);
  ASSERT_TRUE(t.metrics().terminated());
  const int flown = t.trajectory().gains_size();
  EXPECT_LT(flown, d.trajectory().gains_size());
  EXPECT_LT(t.metrics().episode_return(), -1000.0 * (200 - flown));
  for (const auto& st : t.trajectory().states()) {
    EXPECT_LE(std::abs(st.alpha()), 30.0 * sim::kDegToRad);
  }
}

}  // namespace
}  // namespace aeropilot::eval
