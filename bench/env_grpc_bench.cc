// Env-steps per second through gRPC against in-process stepping, in one run:
//   in-process sim::Episode::Step (1 thread, and over the server's thread pool),
//   unary Stats (the floor of a call: no stepping), unary Step of 1 episode
//   (with p50/p99 latency), unary Step batches of 1,
//   16, 256 and 4096 episodes, Session streams (1 episode for latency; batched,
//   1 and 2 streams), and the same Session batches in the columnar form
//   (packed arrays; with the full state, and one case without).
// Prints a table and the ratio of the best gRPC path to in-process stepping.
//
//   env_grpc_bench [--seconds S] [--rounds R] [--target HOST:PORT] [--threads N]
//                  [--json FILE] [--only SUBSTRING] [--metrics]
//
// Without --target the server runs in this process on a loopback port (its
// threads and the client's share the machine, as on one host). Every case is
// set up once and then run in R short slices of S/R seconds, interleaved with
// all other cases (round 1: every case, round 2: every case, ...), so that
// load from other processes on a shared machine falls on all cases alike and
// the ratios stay fair; the figures are totals over all slices. All cases
// hold their episodes at once (~46,000): an external --target needs
// --max-episodes 65536. "cpu us/step"
// is this process's CPU time (client plus in-process server) per env-step, a
// figure that other load hardly changes. --only keeps the in-process cases
// and the gRPC cases whose name contains SUBSTRING. --metrics gives the
// in-process server a /metrics endpoint on a free loopback port (what the
// metrics interceptor costs a call: docs/operations.md).
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <google/protobuf/arena.h>
#include <grpcpp/grpcpp.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "server/env/env_server.h"
#include "server/env/fair_scheduler.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace {

using namespace aeropilot;
using Clock = std::chrono::steady_clock;

const std::vector<double> kGains = {1.2, 0.01, 5.0, -0.25};
constexpr int kEpisodeSteps = 200;  // a client re-Resets its batch this often

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// This process's CPU time: user plus system (the kernel's share: syscalls,
// the loopback socket's copies, thread wake-ups).
double ProcessCpuSeconds(double* system = nullptr) {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const double sys = u.ru_stime.tv_sec + u.ru_stime.tv_usec * 1e-6;
  if (system) *system = sys;
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + sys;
}

Clock::time_point Deadline(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

sim::EpisodeConfig ConfigFor(uint64_t seed) {
  sim::EpisodeRequest r;
  r.seed = seed;
  return sim::ResolveEpisodeConfig(r, 0);
}

v1::ResetRequest ResetOf(const std::vector<uint64_t>& ids, int create) {
  v1::ResetRequest r;
  for (uint64_t id : ids) r.add_episodes()->set_episode_id(id);
  for (int i = 0; i < create; ++i) r.add_episodes();
  return r;
}

v1::StepRequest StepOf(const std::vector<uint64_t>& ids) {
  v1::StepRequest r;
  for (uint64_t id : ids) {
    auto* s = r.add_steps();
    s->set_episode_id(id);
    for (double a : kGains) s->add_action(a);
  }
  return r;
}

void Fail(const char* what, const std::string& message) {
  std::fprintf(stderr, "%s failed: %s\n", what, message.c_str());
  std::exit(1);
}

// One benchmark case: set up once, then run in slices.
class Case {
 public:
  explicit Case(std::string name, bool latency = false)
      : name_(std::move(name)), latency_(latency) {}
  virtual ~Case() = default;
  const std::string& name() const { return name_; }

  // Runs for about `seconds`; adds to the totals.
  void Slice(double seconds) {
    double sys0 = 0, sys1 = 0;
    const double cpu0 = ProcessCpuSeconds(&sys0);
    const auto t0 = Clock::now();
    steps_ += Run(seconds);
    seconds_ += Seconds(Clock::now() - t0);
    cpu_ += ProcessCpuSeconds(&sys1) - cpu0;
    sys_ += sys1 - sys0;
  }

  void ResetTotals() {
    steps_ = seconds_ = cpu_ = sys_ = 0;
    call_us_.clear();
  }

  double steps_per_s() const { return seconds_ > 0 ? steps_ / seconds_ : 0; }
  double cpu_us_per_step() const { return steps_ > 0 ? cpu_ / steps_ * 1e6 : 0; }
  double system_share() const { return cpu_ > 0 ? sys_ / cpu_ : 0; }
  bool has_latency() const { return latency_ && !call_us_.empty(); }
  double Percentile(double p) const {
    std::vector<double> v = call_us_;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
  }
  double MeanCallUs() const {
    double s = 0;
    for (double u : call_us_) s += u;
    return s / call_us_.size();
  }

 protected:
  // Steps until the deadline; returns env-steps done. Per-call times go to
  // Record() when the case measures latency.
  virtual int64_t Run(double seconds) = 0;
  void Record(double us) {
    if (latency_) call_us_.push_back(us);
  }

 private:
  std::string name_;
  bool latency_;
  double steps_ = 0, seconds_ = 0, cpu_ = 0, sys_ = 0;
  std::vector<double> call_us_;
};

class InProcessSingle final : public Case {
 public:
  InProcessSingle() : Case("in-process, 1 thread"), eps_(256) {
    for (size_t i = 0; i < eps_.size(); ++i) eps_[i].Reset(ConfigFor(i));
  }
  int64_t Run(double seconds) override {
    int64_t steps = 0;
    const auto end = Deadline(seconds);
    while (Clock::now() < end) {
      for (auto& e : eps_) {
        if (e.done()) e.Reset(ConfigFor(seed_++));
        e.Step(kGains);
      }
      steps += static_cast<int64_t>(eps_.size());
    }
    return steps;
  }

 private:
  std::vector<sim::Episode> eps_;
  uint64_t seed_ = 1000;
};

class InProcessPool final : public Case {
 public:
  explicit InProcessPool(int workers)
      : Case("in-process, pool"), eps_(4096), pool_(Options(workers)) {
    for (size_t i = 0; i < eps_.size(); ++i) eps_[i].Reset(ConfigFor(i));
  }
  int64_t Run(double seconds) override {
    int64_t steps = 0;
    const auto end = Deadline(seconds);
    while (Clock::now() < end) {
      const absl::Status ran = pool_.ParallelFor(
          eps_.size(), env::WorkOrder{}, [&](size_t i) -> uint64_t { return eps_[i].config().substeps; },
          [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) {
              if (eps_[i].done()) eps_[i].Reset(ConfigFor(i + 7));
              eps_[i].Step(kGains);
            }
          });
      if (!ran.ok()) return steps;
      steps += static_cast<int64_t>(eps_.size());
    }
    return steps;
  }

 private:
  static env::SchedulerOptions Options(int workers) {
    env::SchedulerOptions o;
    o.workers = workers;
    o.runners = 1;
    return o;
  }
  std::vector<sim::Episode> eps_;
  env::FairScheduler pool_;
};

// Unary Step of a batch of n episodes, re-Reset every 200 steps like a client.
class UnaryBatch final : public Case {
 public:
  UnaryBatch(v1::EnvService::Stub& stub, int n, bool latency)
      : Case(latency ? "unary Step, 1 episode" : "unary Step batch " + std::to_string(n),
             latency),
        stub_(stub) {
    grpc::ClientContext ctx;
    v1::ResetResponse r;
    const grpc::Status s = stub_.Reset(&ctx, ResetOf({}, n), &r);
    if (!s.ok()) Fail("Reset", s.error_message());
    std::vector<uint64_t> ids;
    for (const auto& e : r.episodes()) ids.push_back(e.episode_id());
    step_ = StepOf(ids);
    reset_ = ResetOf(ids, 0);
  }
  int64_t Run(double seconds) override {
    int64_t steps = 0;
    const auto end = Deadline(seconds);
    while (Clock::now() < end) {
      if (++k_ > kEpisodeSteps) {
        k_ = 1;
        grpc::ClientContext ctx;
        const grpc::Status s = stub_.Reset(&ctx, reset_, &reset_resp_);
        if (!s.ok()) Fail("Reset", s.error_message());
      }
      const auto t0 = Clock::now();
      grpc::ClientContext ctx;
      const grpc::Status s = stub_.Step(&ctx, step_, &resp_);  // reuses resp_'s memory
      if (!s.ok()) Fail("Step", s.error_message());
      Record(Seconds(Clock::now() - t0) * 1e6);
      steps += resp_.results_size();
    }
    return steps;
  }

 private:
  v1::EnvService::Stub& stub_;
  v1::StepRequest step_;
  v1::ResetRequest reset_;
  v1::StepResponse resp_;
  v1::ResetResponse reset_resp_;
  int k_ = 0;
};

// The floor of a unary call on this machine: Stats, which does no work.
class UnaryStats final : public Case {
 public:
  explicit UnaryStats(v1::EnvService::Stub& stub) : Case("unary Stats (no stepping)", true),
                                                    stub_(stub) {}
  int64_t Run(double seconds) override {
    const auto end = Deadline(seconds);
    while (Clock::now() < end) {
      const auto t0 = Clock::now();
      grpc::ClientContext ctx;
      const grpc::Status s = stub_.Stats(&ctx, v1::StatsRequest{}, &resp_);
      if (!s.ok()) Fail("Stats", s.error_message());
      Record(Seconds(Clock::now() - t0) * 1e6);
    }
    return 0;  // no env-steps
  }

 private:
  v1::EnvService::Stub& stub_;
  v1::StatsResponse resp_;
};

// The name of a Session case: "Session[ columns] 2 streams x 4096[ (no state)]".
std::string SessionName(const char* form, int streams, int n, const char* suffix = "") {
  return std::string("Session") + form + " " + std::to_string(streams) +
         (streams > 1 ? " streams x " : " stream x ") + std::to_string(n) + suffix;
}

// `streams` Session streams with n episodes each, stepping in lockstep (the
// next request after the response, as a trainer that needs the observation),
// re-Reset every 200 steps. `Form` is the wire form: it builds the messages
// and reads the replies, the loop is the same for both:
//   Form(int n, FormArgs...);
//   static constexpr const char* kName;             // "" or " columns"
//   static constexpr bool kLatency;                 // 1-episode cases time calls
//   void FirstReset(v1::ResetRequest*) const;       // creates the n episodes
//   // From the first Reset's reply: the step and re-Reset requests.
//   void Requests(const v1::ResetResponse&, v1::StepRequest*, v1::ResetRequest*);
//   int64_t Read(const v1::StepResponse&);          // env-steps; fails if wrong
template <class Form>
class SessionCase final : public Case {
 public:
  template <class... FormArgs>
  SessionCase(std::string name, v1::EnvService::Stub& stub, int streams, int n,
              FormArgs... form_args)
      : Case(std::move(name), Form::kLatency && n == 1) {
    for (int s = 0; s < streams; ++s) {
      streams_.push_back(std::make_unique<Stream>(stub, Form(n, form_args...)));
    }
  }
  ~SessionCase() override {
    for (auto& s : streams_) s->End();
  }
  int64_t Run(double seconds) override {
    if (streams_.size() == 1) return streams_[0]->Run(seconds, this);
    std::vector<int64_t> steps(streams_.size(), 0);
    std::vector<std::thread> threads;
    for (size_t i = 0; i < streams_.size(); ++i) {
      threads.emplace_back([&, i] { steps[i] = streams_[i]->Run(seconds, nullptr); });
    }
    for (auto& t : threads) t.join();
    int64_t total = 0;
    for (int64_t s : steps) total += s;
    return total;
  }

 private:
  class Stream {
   public:
    Stream(v1::EnvService::Stub& stub, Form form) : form_(std::move(form)), arena_(ArenaOptions()) {
      stream_ = stub.Session(&ctx_);
      v1::SessionRequest req;
      req.set_request_id(++rid_);
      form_.FirstReset(req.mutable_reset());
      v1::SessionResponse resp;
      if (!stream_->Write(req) || !stream_->Read(&resp) || !resp.has_reset()) {
        Fail(Name("Reset").c_str(), resp.error().message());
      }
      form_.Requests(resp.reset(), step_.mutable_step(), reset_.mutable_reset());
    }
    int64_t Run(double seconds, SessionCase* record) {
      int64_t steps = 0;
      const auto end = Deadline(seconds);
      while (Clock::now() < end) {
        if (++k_ > kEpisodeSteps) {
          k_ = 1;
          reset_.set_request_id(++rid_);
          Exchange(reset_);
        }
        const auto t0 = Clock::now();
        step_.set_request_id(++rid_);
        const v1::SessionResponse* r = Exchange(step_);
        if (!r->has_step()) Fail(Name("Step").c_str(), r->error().message());
        if (record) record->Record(Seconds(Clock::now() - t0) * 1e6);
        steps += form_.Read(r->step());
      }
      return steps;
    }
    void End() {
      stream_->WritesDone();
      v1::SessionResponse extra;
      while (stream_->Read(&extra)) {
      }
      stream_->Finish().IgnoreError();
    }

   private:
    static std::string Name(const char* call) {
      return std::string("Session") + Form::kName + " " + call;
    }
    static google::protobuf::ArenaOptions ArenaOptions() {
      google::protobuf::ArenaOptions o;
      o.start_block_size = 16 << 10;
      o.max_block_size = 1 << 20;
      return o;
    }
    // The response on an arena reset per message: parsing 4,096 results then
    // costs a few block allocations, not thousands.
    const v1::SessionResponse* Exchange(const v1::SessionRequest& request) {
      arena_.Reset();
      auto* r = google::protobuf::Arena::CreateMessage<v1::SessionResponse>(&arena_);
      if (!stream_->Write(request) || !stream_->Read(r)) Fail("Session", "stream broken");
      return r;
    }

    Form form_;
    grpc::ClientContext ctx_;
    std::unique_ptr<grpc::ClientReaderWriter<v1::SessionRequest, v1::SessionResponse>> stream_;
    google::protobuf::Arena arena_;
    v1::SessionRequest step_, reset_;
    uint64_t rid_ = 0;
    int k_ = 0;
  };
  std::vector<std::unique_ptr<Stream>> streams_;
};

// The per-episode form: one item per episode in requests and replies.
class ItemForm {
 public:
  static constexpr const char* kName = "";
  static constexpr bool kLatency = true;  // a 1-episode case measures latency
  explicit ItemForm(int n) : n_(n) {}
  void FirstReset(v1::ResetRequest* reset) const { *reset = ResetOf({}, n_); }
  void Requests(const v1::ResetResponse& first, v1::StepRequest* step,
                v1::ResetRequest* reset) const {
    std::vector<uint64_t> ids;
    for (const auto& e : first.episodes()) ids.push_back(e.episode_id());
    *step = StepOf(ids);
    *reset = ResetOf(ids, 0);
  }
  int64_t Read(const v1::StepResponse& step) const { return step.results_size(); }

 private:
  int n_;
};

// The columnar form (env.proto, "Columnar batches"): ids and actions as
// packed arrays, results as packed columns (with the full state unless
// `with_state` is false), re-Reset with one shared options message. The
// client copies the observations, rewards and flags out of the reply, as a
// vectorised environment hands them on.
class ColumnForm {
 public:
  static constexpr const char* kName = " columns";
  static constexpr bool kLatency = false;
  ColumnForm(int n, bool with_state)
      : n_(n), with_state_(with_state), observations_(n * 3), rewards_(n), done_(n) {}
  void FirstReset(v1::ResetRequest* reset) const {
    reset->mutable_columns()->set_episode_ids(std::string(n_ * sizeof(uint64_t), '\0'));
  }
  void Requests(const v1::ResetResponse& first, v1::StepRequest* step_request,
                v1::ResetRequest* reset) const {
    const std::string& ids = first.columns().episode_ids();
    auto* step = step_request->mutable_columns();
    step->set_episode_ids(ids);
    step->set_action_dim(static_cast<uint32_t>(kGains.size()));
    std::vector<double> actions;
    for (int i = 0; i < n_; ++i) actions.insert(actions.end(), kGains.begin(), kGains.end());
    step->set_actions(std::string(reinterpret_cast<const char*>(actions.data()),
                                  actions.size() * sizeof(double)));
    step->set_with_state(with_state_);
    reset->mutable_columns()->set_episode_ids(ids);
    reset->mutable_columns()->set_with_state(with_state_);
  }
  int64_t Read(const v1::StepResponse& step) {
    const v1::ResultColumns& c = step.columns();
    if (c.observations().size() != observations_.size() * sizeof(double)) {
      Fail("Session columns Step", "observations of the wrong size");
    }
    std::memcpy(observations_.data(), c.observations().data(), c.observations().size());
    std::memcpy(rewards_.data(), c.rewards().data(), c.rewards().size());
    std::memcpy(done_.data(), c.terminated().data(), c.terminated().size());
    return c.rows();
  }

 private:
  int n_;
  bool with_state_;
  std::vector<double> observations_, rewards_;
  std::vector<uint8_t> done_;
};

}  // namespace

int main(int argc, char** argv) {
  double seconds = 3.0;
  int rounds = 15;
  std::string target;
  std::string json_path;
  std::string only;
  int threads = 0;
  bool metrics = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : "0"; };
    if (a == "--seconds") seconds = std::stod(next());
    else if (a == "--rounds") rounds = std::max(1, std::stoi(next()));
    else if (a == "--target") target = next();
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--json") json_path = next();
    else if (a == "--only") only = next();
    else if (a == "--metrics") metrics = true;
    else {
      std::fprintf(stderr,
                   "usage: %s [--seconds S] [--rounds R] [--target HOST:PORT] [--threads N] "
                   "[--json FILE] [--only SUBSTRING] [--metrics]\n",
                   argv[0]);
      return 2;
    }
  }
  env::ConfigureProcess();
  std::unique_ptr<env::EnvServer> server;
  if (target.empty()) {
    env::EnvServerConfig config;
    config.address = "127.0.0.1:0";
    config.threads = threads;
    config.limits.max_episodes = 1 << 16;  // all cases hold ~46,000 episodes at once
    if (metrics) config.metrics_address = "127.0.0.1:0";
    server = std::make_unique<env::EnvServer>(config);
    if (const absl::Status started = server->Start(); !started.ok()) {
      Fail("server start", std::string(started.message()));
    }
    target = server->address();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(-1);
  auto channel = grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
  auto stub = v1::EnvService::NewStub(channel);
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int workers = threads > 0 ? threads : hw;  // the server's default (EnvCore)

  std::vector<std::unique_ptr<Case>> cases;
  const auto wanted = [&](const std::string& name) {
    return only.empty() || name.find(only) != std::string::npos;
  };
  cases.push_back(std::make_unique<InProcessSingle>());
  cases.push_back(std::make_unique<InProcessPool>(workers));
  if (wanted("unary Stats")) cases.push_back(std::make_unique<UnaryStats>(*stub));
  if (wanted("unary Step, 1 episode")) cases.push_back(std::make_unique<UnaryBatch>(*stub, 1, true));
  for (int n : {1, 16, 256, 4096}) {
    if (wanted("unary Step batch " + std::to_string(n))) {
      cases.push_back(std::make_unique<UnaryBatch>(*stub, n, false));
    }
  }
  for (auto [streams, n] : std::vector<std::pair<int, int>>{{1, 1}, {1, 256}, {1, 4096},
                                                             {2, 2048}, {2, 4096}}) {
    const std::string name = SessionName(ItemForm::kName, streams, n);
    if (wanted(name)) {
      cases.push_back(std::make_unique<SessionCase<ItemForm>>(name, *stub, streams, n));
    }
  }
  for (auto [streams, n, with_state] : std::vector<std::tuple<int, int, bool>>{
           {1, 256, true}, {1, 4096, true}, {2, 2048, true}, {2, 4096, true}, {2, 4096, false}}) {
    const std::string name =
        SessionName(ColumnForm::kName, streams, n, with_state ? "" : " (no state)");
    if (wanted(name)) {
      cases.push_back(
          std::make_unique<SessionCase<ColumnForm>>(name, *stub, streams, n, with_state));
    }
  }

  std::printf("env_grpc_bench: target %s%s, %d hardware threads, %d worker threads, %.1f s per "
              "case in %d interleaved slices, 5 substeps\n",
              target.c_str(), server ? " (in-process server)" : "", hw, workers, seconds, rounds);
  std::fflush(stdout);
  double load_before[3] = {0, 0, 0};
  getloadavg(load_before, 3);
  for (auto& c : cases) {
    c->Slice(0.05);  // warm up every channel and stream
    c->ResetTotals();
  }
  const double slice = seconds / rounds;
  for (int r = 0; r < rounds; ++r) {
    for (auto& c : cases) c->Slice(slice);
  }
  double load_after[3] = {0, 0, 0};
  getloadavg(load_after, 3);

  // "per CPU": in-process CPU per step over this case's, i.e. the throughput
  // this path reaches with the same CPU as in-process stepping on one thread.
  // "sys": the kernel's share of the case's CPU time.
  std::printf("%-44s %12s %9s %11s %8s %5s\n", "case", "env-steps/s", "us/step", "cpu us/step",
              "per CPU", "sys");
  for (const auto& c : cases) {
    if (c->steps_per_s() > 0) {
      std::printf("%-44s %12.0f %9.3f %11.3f %7.0f%% %4.0f%%", c->name().c_str(),
                  c->steps_per_s(), 1e6 / c->steps_per_s(), c->cpu_us_per_step(),
                  100 * cases[0]->cpu_us_per_step() / c->cpu_us_per_step(),
                  100 * c->system_share());
    } else {
      std::printf("%-44s %12s %9s %11s %8s %5s", c->name().c_str(), "-", "-", "-", "-", "-");
    }
    if (c->has_latency()) {
      std::printf("   p50 %6.1f us  p99 %7.1f us  mean %6.1f us", c->Percentile(0.5),
                  c->Percentile(0.99), c->MeanCallUs());
    }
    std::printf("\n");
  }
  const Case& single = *cases[0];
  const Case& pool = *cases[1];
  const Case* best = nullptr;      // by wall-clock throughput
  const Case* cheapest = nullptr;  // by CPU per env-step
  for (size_t i = 2; i < cases.size(); ++i) {
    if (cases[i]->steps_per_s() <= 0) continue;
    if (!best || cases[i]->steps_per_s() > best->steps_per_s()) best = cases[i].get();
    if (!cheapest || cases[i]->cpu_us_per_step() < cheapest->cpu_us_per_step()) {
      cheapest = cases[i].get();
    }
  }
  std::printf("load average %.1f before, %.1f after\n", load_before[0], load_after[0]);
  if (best) {
    std::printf("best gRPC path (wall clock): %s, %.0f env-steps/s = %.0f %% of in-process on "
                "1 thread, %.0f %% of in-process over the pool (%d threads)\n",
                best->name().c_str(), best->steps_per_s(),
                100 * best->steps_per_s() / single.steps_per_s(),
                100 * best->steps_per_s() / pool.steps_per_s(), workers);
    std::printf("best gRPC path (per CPU): %s, %.3f us CPU per env-step = %.0f %% of "
                "in-process throughput for the same CPU\n",
                cheapest->name().c_str(), cheapest->cpu_us_per_step(),
                100 * single.cpu_us_per_step() / cheapest->cpu_us_per_step());
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << "{\n  \"target\": \"" << target << "\",\n  \"seconds_per_case\": " << seconds
        << ",\n  \"slices\": " << rounds << ",\n  \"workers\": " << workers
        << ",\n  \"hardware_threads\": " << hw << ",\n  \"load_average_before\": "
        << load_before[0] << ",\n  \"load_average_after\": " << load_after[0]
        << ",\n  \"cases\": [\n";
    for (size_t i = 0; i < cases.size(); ++i) {
      const Case& c = *cases[i];
      out << "    {\"name\": \"" << c.name() << "\", \"steps_per_s\": " << c.steps_per_s();
      if (c.steps_per_s() > 0) {
        out << ", \"cpu_us_per_step\": " << c.cpu_us_per_step()
            << ", \"system_share\": " << c.system_share();
      }
      if (c.has_latency()) {
        out << ", \"p50_us\": " << c.Percentile(0.5) << ", \"p99_us\": " << c.Percentile(0.99)
            << ", \"mean_us\": " << c.MeanCallUs();
      }
      out << "}" << (i + 1 < cases.size() ? "," : "") << "\n";
    }
    out << "  ]";
    if (best) {
      out << ",\n  \"best\": \"" << best->name() << "\",\n  \"ratio_to_in_process_1_thread\": "
          << best->steps_per_s() / single.steps_per_s() << ",\n  \"ratio_to_in_process_pool\": "
          << best->steps_per_s() / pool.steps_per_s() << ",\n  \"best_per_cpu\": \""
          << cheapest->name() << "\",\n  \"per_cpu_ratio_to_in_process\": "
          << single.cpu_us_per_step() / cheapest->cpu_us_per_step();
    }
    out << "\n}\n";
  }
  cases.clear();  // ends the streams
  if (server) {
    server->Shutdown(std::chrono::milliseconds(100));
    server->Wait();
  }
  return 0;
}
