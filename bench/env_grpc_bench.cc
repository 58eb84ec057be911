// Env-steps per second through gRPC against in-process stepping, in one run:
//   in-process sim::Episode::Step (1 thread, and the server's thread pool),
//   unary Step of 1 episode (with p50/p99 latency), unary Step batches of 1,
//   16, 256 and 4096 episodes, Session streams (batched, 1 and 2 streams).
// Prints a table and the ratio of the best gRPC path to in-process stepping.
//
//   env_grpc_bench [--seconds S] [--rounds R] [--target HOST:PORT] [--threads N]
//                  [--json FILE] [--only SUBSTRING]
// Without --target the server runs in this process on a loopback port (its
// threads and the client's share the machine, as on one host). Every case
// runs once per round, rounds interleave all cases, and the best round of
// each case is reported (robust to other load on the machine). "cpu us/step"
// is this process's CPU time (client and in-process server) per env-step.
// --only runs the in-process cases and the gRPC cases whose name contains it.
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
#include <vector>

#include <sys/resource.h>

#include <google/protobuf/arena.h>
#include <grpcpp/grpcpp.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "server/env/env_server.h"
#include "server/env/thread_pool.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace {

using namespace aeropilot;
using Clock = std::chrono::steady_clock;

const std::vector<double> kGains = {1.2, 0.01, 5.0, -0.25};
constexpr int kEpisodeSteps = 200;

struct Figure {
  std::string name;
  double steps_per_s = 0;
  double cpu_us_per_step = 0;
  double p50_us = -1, p99_us = -1, mean_us = -1;  // per call, where measured
};

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// Runs `iteration` (returns env-steps done) until `seconds` have passed.
double StepsPerSecond(double seconds, const std::function<int64_t()>& iteration,
                      std::vector<double>* call_us = nullptr) {
  int64_t steps = 0;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    const auto t0 = Clock::now();
    steps += iteration();
    if (call_us) call_us->push_back(Seconds(Clock::now() - t0) * 1e6);
  }
  return static_cast<double>(steps) / Seconds(Clock::now() - start);
}

void Percentiles(std::vector<double> us, Figure* f) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  f->p50_us = us[us.size() / 2];
  f->p99_us = us[std::min(us.size() - 1, us.size() * 99 / 100)];
  double sum = 0;
  for (double u : us) sum += u;
  f->mean_us = sum / us.size();
}

sim::EpisodeConfig ConfigFor(uint64_t seed) {
  sim::EpisodeRequest r;
  r.seed = seed;
  return sim::ResolveEpisodeConfig(r, 0);
}

// In-process: n episodes stepped in a loop on one thread (restarted when done).
Figure InProcessSingle(double seconds) {
  constexpr int n = 256;
  std::vector<sim::Episode> eps(n);
  for (int i = 0; i < n; ++i) eps[i].Reset(ConfigFor(i));
  uint64_t seed = n;
  Figure f{"in-process, 1 thread"};
  f.steps_per_s = StepsPerSecond(seconds, [&] {
    for (auto& e : eps) {
      if (e.done()) e.Reset(ConfigFor(seed++));
      e.Step(kGains);
    }
    return int64_t{n};
  });
  return f;
}

// In-process over the server's thread pool (all cores), 4096 episodes.
Figure InProcessPool(double seconds, int workers) {
  constexpr int n = 4096;
  std::vector<sim::Episode> eps(n);
  for (int i = 0; i < n; ++i) eps[i].Reset(ConfigFor(i));
  env::ThreadPool pool(workers);
  Figure f{"in-process, pool"};
  f.steps_per_s = StepsPerSecond(seconds, [&] {
    pool.ParallelFor(n, 32, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        if (eps[i].done()) eps[i].Reset(ConfigFor(i + 7));
        eps[i].Step(kGains);
      }
    });
    return int64_t{n};
  });
  return f;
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

bool Check(const grpc::Status& s, const char* what) {
  if (!s.ok()) std::fprintf(stderr, "%s failed: %s\n", what, s.error_message().c_str());
  return s.ok();
}

// Unary Step batches of n episodes (re-Reset every 200 steps, like a client).
Figure UnaryBatch(v1::EnvService::Stub& stub, int n, double seconds, bool latency) {
  std::vector<uint64_t> ids;
  {
    grpc::ClientContext ctx;
    v1::ResetResponse r;
    if (!Check(stub.Reset(&ctx, ResetOf({}, n), &r), "Reset")) return {};
    for (const auto& e : r.episodes()) ids.push_back(e.episode_id());
  }
  const v1::StepRequest step = StepOf(ids);
  const v1::ResetRequest reset = ResetOf(ids, 0);
  v1::StepResponse resp;
  v1::ResetResponse reset_resp;
  int k = 0;
  std::vector<double> us;
  Figure f{n == 1 && latency ? "unary Step, 1 episode" : "unary Step batch " + std::to_string(n)};
  f.steps_per_s = StepsPerSecond(
      seconds,
      [&] {
        if (++k > kEpisodeSteps) {
          k = 1;
          grpc::ClientContext ctx;
          Check(stub.Reset(&ctx, reset, &reset_resp), "Reset");
        }
        grpc::ClientContext ctx;
        if (!Check(stub.Step(&ctx, step, &resp), "Step")) return int64_t{0};
        return static_cast<int64_t>(resp.results_size());
      },
      latency ? &us : nullptr);
  Percentiles(std::move(us), &f);
  {
    grpc::ClientContext ctx;
    v1::CloseRequest c;
    for (uint64_t id : ids) c.add_episode_ids(id);
    v1::CloseResponse cr;
    stub.Close(&ctx, c, &cr);
  }
  return f;
}

// `streams` Session streams, each with n episodes, stepping in lockstep (the
// next request after the response, as a trainer that needs the observation).
Figure SessionBatch(v1::EnvService::Stub& stub, int streams, int n, double seconds) {
  std::vector<double> rates(streams, 0.0);
  std::vector<std::vector<double>> us(streams);
  std::vector<std::thread> threads;
  std::atomic<int> ready{0};
  for (int s = 0; s < streams; ++s) {
    threads.emplace_back([&, s] {
      grpc::ClientContext ctx;
      auto stream = stub.Session(&ctx);
      v1::SessionRequest req;
      v1::SessionResponse resp;
      uint64_t rid = 0;
      req.set_request_id(++rid);
      *req.mutable_reset() = ResetOf({}, n);
      if (!stream->Write(req) || !stream->Read(&resp) || !resp.has_reset()) {
        std::fprintf(stderr, "Session reset failed: %s\n", resp.error().message().c_str());
        return;
      }
      std::vector<uint64_t> ids;
      for (const auto& e : resp.reset().episodes()) ids.push_back(e.episode_id());
      v1::SessionRequest step;
      *step.mutable_step() = StepOf(ids);
      v1::SessionRequest reset;
      *reset.mutable_reset() = ResetOf(ids, 0);
      ++ready;
      while (ready.load() < streams) std::this_thread::yield();
      int k = 0;
      google::protobuf::ArenaOptions options;
      options.start_block_size = 16 << 10;
      options.max_block_size = 1 << 20;
      google::protobuf::Arena arena(options);
      rates[s] = StepsPerSecond(
          seconds,
          [&] {
            if (++k > kEpisodeSteps) {
              k = 1;
              reset.set_request_id(++rid);
              stream->Write(reset);
              stream->Read(&resp);
            }
            step.set_request_id(++rid);
            // The response on an arena reset per message: parsing 4,096
            // results then costs a few block allocations, not thousands.
            arena.Reset();
            auto* r = google::protobuf::Arena::CreateMessage<v1::SessionResponse>(&arena);
            if (!stream->Write(step) || !stream->Read(r) || !r->has_step()) {
              std::fprintf(stderr, "Session step failed: %s\n", r->error().message().c_str());
              return int64_t{0};
            }
            return static_cast<int64_t>(r->step().results_size());
          },
          n == 1 ? &us[s] : nullptr);
      stream->WritesDone();
      while (stream->Read(&resp)) {
      }
      stream->Finish().IgnoreError();
    });
  }
  for (auto& t : threads) t.join();
  Figure f{"Session " + std::to_string(streams) + " stream" + (streams > 1 ? "s" : "") + " x " +
           std::to_string(n)};
  for (double r : rates) f.steps_per_s += r;
  if (n == 1) {
    std::vector<double> all;
    for (auto& v : us) all.insert(all.end(), v.begin(), v.end());
    Percentiles(std::move(all), &f);
  }
  return f;
}

void Print(const Figure& f) {
  std::printf("%-28s %12.0f %9.3f %9.3f", f.name.c_str(), f.steps_per_s, 1e6 / f.steps_per_s,
              f.cpu_us_per_step);
  if (f.p50_us >= 0) {
    std::printf("   p50 %7.1f us  p99 %7.1f us  mean %7.1f us", f.p50_us, f.p99_us, f.mean_us);
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 2.0;
  std::string target;
  std::string json_path;
  int threads = 0;
  int rounds = 3;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--seconds") seconds = std::stod(next());
    else if (a == "--target") target = next();
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--json") json_path = next();
    else if (a == "--only") only = next();
    else if (a == "--rounds") rounds = std::max(1, std::stoi(next()));
    else {
      std::fprintf(stderr, "usage: %s [--seconds S] [--rounds R] [--target HOST:PORT] "
                   "[--threads N] [--json FILE] [--only SUBSTRING]\n", argv[0]);
      return 2;
    }
  }
  env::ConfigureProcess();
  std::unique_ptr<env::EnvServer> server;
  if (target.empty()) {
    env::EnvServerConfig config;
    config.address = "127.0.0.1:0";
    config.threads = threads;
    server = std::make_unique<env::EnvServer>(config);
    std::string error;
    if (!server->Start(&error)) {
      std::fprintf(stderr, "server: %s\n", error.c_str());
      return 1;
    }
    target = server->address();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(-1);
  auto channel = grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
  auto stub = v1::EnvService::NewStub(channel);
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int workers = threads > 0 ? threads : std::max(hw - 1, 1);

  std::printf("env_grpc_bench: target %s%s, %d hardware threads, %d worker threads, "
              "%.1f s per case, best of %d rounds, 5 substeps\n",
              target.c_str(), server ? " (in-process server)" : "", hw, workers, seconds, rounds);

  struct Case {
    std::string name;
    std::function<Figure()> run;
  };
  std::vector<Case> cases = {
      {"in-process, 1 thread", [&] { return InProcessSingle(seconds); }},
      {"in-process, pool", [&] { return InProcessPool(seconds, workers); }},
      {"unary Step, 1 episode", [&] { return UnaryBatch(*stub, 1, seconds, true); }},
  };
  for (int n : {1, 16, 256, 4096}) {
    cases.push_back({"unary Step batch " + std::to_string(n),
                     [&, n] { return UnaryBatch(*stub, n, seconds, false); }});
  }
  for (auto [streams, n] : std::vector<std::pair<int, int>>{{1, 1}, {1, 256}, {1, 4096},
                                                             {2, 2048}, {2, 4096}}) {
    cases.push_back({"Session " + std::to_string(streams) +
                         (streams > 1 ? " streams x " : " stream x ") + std::to_string(n),
                     [&, streams, n] { return SessionBatch(*stub, streams, n, seconds); }});
  }
  std::erase_if(cases, [&](const Case& c) {
    return !only.empty() && c.name.rfind("in-process", 0) != 0 &&
           c.name.find(only) == std::string::npos;
  });

  UnaryBatch(*stub, 1, 0.2, false);  // warm the channel up
  std::vector<Figure> figures(cases.size());
  for (int round = 0; round < rounds; ++round) {
    for (size_t i = 0; i < cases.size(); ++i) {
      const double cpu0 = ProcessCpuSeconds();
      const auto t0 = Clock::now();
      Figure f = cases[i].run();
      const double steps = f.steps_per_s * Seconds(Clock::now() - t0);
      f.cpu_us_per_step = steps > 0 ? (ProcessCpuSeconds() - cpu0) / steps * 1e6 : 0;
      f.name = cases[i].name;
      if (f.steps_per_s > figures[i].steps_per_s) {
        // Keep the best round's throughput; latency from the best p50.
        const Figure old = figures[i];
        figures[i] = f;
        if (old.p50_us >= 0 && old.p50_us < f.p50_us) {
          figures[i].p50_us = old.p50_us;
          figures[i].p99_us = old.p99_us;
          figures[i].mean_us = old.mean_us;
        }
      } else if (f.p50_us >= 0 && f.p50_us < figures[i].p50_us) {
        figures[i].p50_us = f.p50_us;
        figures[i].p99_us = f.p99_us;
        figures[i].mean_us = f.mean_us;
      }
    }
    std::fprintf(stderr, "round %d of %d done\n", round + 1, rounds);
  }
  std::printf("%-28s %12s %9s %9s\n", "case", "env-steps/s", "us/step", "cpu us/step");
  for (const auto& f : figures) Print(f);
  const Figure single = figures[0];
  const Figure pool = figures[1];
  if (figures.size() < 3) return 0;

  const Figure* best = nullptr;
  for (size_t i = 2; i < figures.size(); ++i) {
    if (!best || figures[i].steps_per_s > best->steps_per_s) best = &figures[i];
  }
  std::printf("best gRPC path: %s, %.0f env-steps/s = %.0f %% of in-process 1 thread, "
              "%.0f %% of in-process over the pool (%d threads)\n",
              best->name.c_str(), best->steps_per_s, 100 * best->steps_per_s / single.steps_per_s,
              100 * best->steps_per_s / pool.steps_per_s, workers + 1);
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << "{\n  \"target\": \"" << target << "\",\n  \"seconds\": " << seconds
        << ",\n  \"rounds\": " << rounds << ",\n  \"workers\": " << workers
        << ",\n  \"hardware_threads\": " << hw << ",\n  \"cases\": [\n";
    for (size_t i = 0; i < figures.size(); ++i) {
      const auto& f = figures[i];
      out << "    {\"name\": \"" << f.name << "\", \"steps_per_s\": " << f.steps_per_s
          << ", \"cpu_us_per_step\": " << f.cpu_us_per_step;
      if (f.p50_us >= 0) {
        out << ", \"p50_us\": " << f.p50_us << ", \"p99_us\": " << f.p99_us
            << ", \"mean_us\": " << f.mean_us;
      }
      out << "}" << (i + 1 < figures.size() ? "," : "") << "\n";
    }
    out << "  ],\n  \"best\": \"" << best->name << "\",\n  \"ratio_to_in_process_1_thread\": "
        << best->steps_per_s / single.steps_per_s << ",\n  \"ratio_to_in_process_pool\": "
        << best->steps_per_s / pool.steps_per_s << "\n}\n";
  }
  if (server) {
    server->Shutdown(std::chrono::milliseconds(100));
    server->Wait();
  }
  return 0;
}
