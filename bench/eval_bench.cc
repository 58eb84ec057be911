// Robustness Monte Carlo, margin search and baseline design, in-process and
// through EvalService on loopback (the targets are wall-clock on
// this machine, so every benchmark reports real time).
#include <atomic>
#include <memory>
#include <thread>

#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "server/eval/baseline_design.h"
#include "server/eval/batch.h"
#include "server/eval/eval_service.h"
#include "server/eval/gain_policy.h"
#include "server/eval/margins.h"

namespace aeropilot::eval {
namespace {

const std::string kTable =
    std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv";

std::shared_ptr<const GainPolicy> Baseline() {
  static auto p = LoadBaselinePolicy(kTable).value();
  return p;
}

// In-process: 1000 samples at alpha0 0, Mach 3, 10 km, +-40 %.
void BM_Robustness1000InProcess(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  std::vector<sim::EpisodeConfig> configs(1000);
  for (size_t i = 0; i < configs.size(); ++i) {
    configs[i].alpha0_rad = 0;
    configs[i].mach0 = 3;
    configs[i].h0_m = 10000;
    configs[i].aero_scale = DrawAeroScale(SeedFor(1, i), 0.4);
  }
  std::vector<EpisodeRun> runs;
  for (auto _ : state) {
    RunEpisodes(*Baseline(), configs, 1, false, threads, nullptr, nullptr, &runs);
    benchmark::DoNotOptimize(Summarise(runs));
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(1000.0 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Robustness1000InProcess)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Margins3HeightsInProcess(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const double heights[3] = {6000, 8000, 10000};
  for (auto _ : state) {
    std::vector<HeightMarginResult> r(3);
    ParallelFor(3, threads, nullptr,
                [&](size_t i) { r[i] = ComputeMargins(*Baseline(), heights[i], MarginOptions{}); });
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Margins3HeightsInProcess)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Through gRPC on loopback: the service with 2 worker threads per request.
class Service {
 public:
  Service() {
    EvalServiceOptions o;
    o.baseline = Baseline();
    o.threads_per_request = 2;
    impl_ = std::make_unique<EvalServiceImpl>(o);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(impl_.get());
    server_ = b.BuildAndStart();
    stub_ = v1::EvalService::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                         grpc::InsecureChannelCredentials()));
  }
  ~Service() { server_->Shutdown(); }
  v1::EvalService::Stub& stub() { return *stub_; }

 private:
  std::unique_ptr<EvalServiceImpl> impl_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::EvalService::Stub> stub_;
};

template <typename Reader, typename Resp>
void Drain(Reader& reader, Resp& r, benchmark::State& state) {
  while (reader->Read(&r)) {
  }
  if (!reader->Finish().ok()) state.SkipWithError("call failed");
}

void BM_Robustness1000Grpc(benchmark::State& state) {
  Service s;
  v1::RobustnessRequest req;
  req.mutable_policy()->mutable_baseline();
  req.set_samples(1000);
  req.set_seed(1);
  for (auto _ : state) {
    grpc::ClientContext ctx;
    auto reader = s.stub().Robustness(&ctx, req);
    v1::RobustnessResponse r;
    Drain(reader, r, state);
  }
}
BENCHMARK(BM_Robustness1000Grpc)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Margins3HeightsGrpc(benchmark::State& state) {
  Service s;
  v1::MarginsRequest req;
  req.mutable_policy()->mutable_baseline();
  req.set_include_responses(state.range(0) != 0);
  for (auto _ : state) {
    grpc::ClientContext ctx;
    auto reader = s.stub().Margins(&ctx, req);
    v1::MarginsResponse r;
    Drain(reader, r, state);
  }
}
BENCHMARK(BM_Margins3HeightsGrpc)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BaselineTableDesign(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(DesignBaselineTable(BaselineDesignSpec{}, 2));
}
BENCHMARK(BM_BaselineTableDesign)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace aeropilot::eval

BENCHMARK_MAIN();
