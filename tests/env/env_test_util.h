// Shared helpers of the env service tests: an in-process server on a free
// loopback port, a blocking Session client, request builders and in-process
// reference stepping.
#pragma once

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "server/env/env_server.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace aeropilot::env::testing {

inline EnvServerConfig TestConfig() {
  EnvServerConfig c;
  c.address = "127.0.0.1:0";
  c.threads = 2;
  return c;
}

class TestServer {
 public:
  explicit TestServer(EnvServerConfig config = TestConfig()) : server_(config) {
    if (const absl::Status started = server_.Start(); !started.ok()) {
      ADD_FAILURE() << "server did not start: " << started;
      return;
    }
    channel_ = NewChannel();
    stub_ = v1::EnvService::NewStub(channel_);
  }

  std::shared_ptr<grpc::Channel> NewChannel() const {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(-1);
    args.SetMaxSendMessageSize(-1);
    // A channel of its own (no subchannel sharing) so tests can cut one off.
    args.SetInt("grpc.use_local_subchannel_pool", 1);
    return grpc::CreateCustomChannel(server_.address(), grpc::InsecureChannelCredentials(), args);
  }

  EnvServer& server() { return server_; }
  EnvCore& core() { return server_.core(); }
  v1::EnvService::Stub& stub() { return *stub_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }

  v1::StatsResponse Stats() {
    grpc::ClientContext ctx;
    v1::StatsResponse r;
    EXPECT_TRUE(stub_->Stats(&ctx, v1::StatsRequest{}, &r).ok());
    return r;
  }

  // True if a GetSpec round trip works (the server still serves).
  bool Serving() {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::GetSpecResponse r;
    return stub_->GetSpec(&ctx, v1::GetSpecRequest{}, &r).ok() && r.dt() > 0;
  }

 private:
  EnvServer server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::EnvService::Stub> stub_;
};

inline v1::EpisodeOptions Options(uint64_t seed) {
  v1::EpisodeOptions o;
  o.set_seed(seed);
  return o;
}

inline v1::ResetRequest NewEpisodes(int n, const v1::EpisodeOptions& options = {}) {
  v1::ResetRequest r;
  for (int i = 0; i < n; ++i) *r.add_episodes()->mutable_options() = options;
  return r;
}

inline std::vector<double> kGoodGains() { return {1.2, 0.01, 5.0, -0.25}; }

inline v1::StepRequest StepAll(const std::vector<uint64_t>& ids,
                               const std::vector<double>& action = kGoodGains()) {
  v1::StepRequest r;
  for (uint64_t id : ids) {
    auto* s = r.add_steps();
    s->set_episode_id(id);
    for (double a : action) s->add_action(a);
  }
  return r;
}

// The episode ids of a reply of either form.
inline std::vector<uint64_t> Ids(const v1::ResetResponse& r) {
  std::vector<uint64_t> ids;
  for (const auto& e : r.episodes()) ids.push_back(e.episode_id());
  for (size_t i = 0; i < r.columns().episode_ids().size() / sizeof(uint64_t); ++i) {
    uint64_t id;
    std::memcpy(&id, r.columns().episode_ids().data() + i * sizeof id, sizeof id);
    ids.push_back(id);
  }
  return ids;
}

// One unary call on a fresh context: its status, the response into `out`.
template <class Request, class Response>
grpc::Status UnaryStatus(grpc::Status (v1::EnvService::Stub::*method)(grpc::ClientContext*,
                                                                      const Request&, Response*),
                         v1::EnvService::Stub& stub, const Request& req, Response* out) {
  grpc::ClientContext ctx;
  Response r;
  grpc::Status s = (stub.*method)(&ctx, req, &r);
  if (out) *out = r;
  return s;
}

inline grpc::Status StepStatus(v1::EnvService::Stub& stub, const v1::StepRequest& req,
                               v1::StepResponse* out = nullptr) {
  return UnaryStatus(&v1::EnvService::Stub::Step, stub, req, out);
}

inline grpc::Status ResetStatus(v1::EnvService::Stub& stub, const v1::ResetRequest& req,
                                v1::ResetResponse* out = nullptr) {
  return UnaryStatus(&v1::EnvService::Stub::Reset, stub, req, out);
}

// Unary helpers that fail the test on a non-OK status.
inline std::vector<uint64_t> ResetOk(v1::EnvService::Stub& stub, const v1::ResetRequest& req,
                                     v1::ResetResponse* out = nullptr) {
  v1::ResetResponse r;
  const grpc::Status s = ResetStatus(stub, req, &r);
  EXPECT_TRUE(s.ok()) << s.error_code() << " " << s.error_message();
  if (out) *out = r;
  return Ids(r);
}

inline v1::StepResponse StepOk(v1::EnvService::Stub& stub, const v1::StepRequest& req) {
  v1::StepResponse r;
  const grpc::Status s = StepStatus(stub, req, &r);
  EXPECT_TRUE(s.ok()) << s.error_code() << " " << s.error_message();
  return r;
}

// A blocking client of one Session stream: one request, one response.
class SessionClient {
 public:
  explicit SessionClient(v1::EnvService::Stub& stub) {
    stream_ = stub.Session(&context_);
  }
  ~SessionClient() {
    if (stream_ && !finished_) {
      context_.TryCancel();
      stream_->Finish().IgnoreError();
    }
  }

  bool Send(const v1::SessionRequest& r) { return stream_->Write(r); }
  bool Receive(v1::SessionResponse* r) { return stream_->Read(r); }

  v1::SessionResponse Call(v1::SessionRequest r) {
    r.set_request_id(++next_id_);
    v1::SessionResponse out;
    EXPECT_TRUE(Send(r));
    EXPECT_TRUE(Receive(&out));
    EXPECT_EQ(out.request_id(), r.request_id());
    return out;
  }
  v1::SessionResponse Reset(const v1::ResetRequest& reset) {
    v1::SessionRequest r;
    *r.mutable_reset() = reset;
    return Call(r);
  }
  v1::SessionResponse Step(const v1::StepRequest& step) {
    v1::SessionRequest r;
    *r.mutable_step() = step;
    return Call(r);
  }
  v1::SessionResponse Close(const std::vector<uint64_t>& ids) {
    v1::SessionRequest r;
    for (uint64_t id : ids) r.mutable_close()->add_episode_ids(id);
    return Call(r);
  }
  std::vector<uint64_t> ResetIds(const v1::ResetRequest& reset) {
    const v1::SessionResponse r = Reset(reset);
    EXPECT_TRUE(r.has_reset()) << r.error().message();
    return Ids(r.reset());
  }

  // Half-closes and waits for the server's status.
  grpc::Status End() {
    stream_->WritesDone();
    v1::SessionResponse extra;
    while (stream_->Read(&extra)) {
    }
    finished_ = true;
    return stream_->Finish();
  }
  void Cancel() { context_.TryCancel(); }

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::SessionRequest, v1::SessionResponse>> stream_;
  uint64_t next_id_ = 0;
  bool finished_ = false;
};

// Waits until pred() or the timeout; returns pred().
template <class Pred>
bool Eventually(Pred pred, std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

inline bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every double of a result compared bit for bit.
inline void ExpectSameResult(const v1::EpisodeResult& a, const v1::EpisodeResult& b) {
  ASSERT_EQ(a.observation_size(), b.observation_size());
  for (int i = 0; i < a.observation_size(); ++i) {
    EXPECT_TRUE(BitEqual(a.observation(i), b.observation(i))) << "observation " << i;
  }
  EXPECT_TRUE(BitEqual(a.reward(), b.reward()));
  EXPECT_EQ(a.terminated(), b.terminated());
  EXPECT_EQ(a.truncated(), b.truncated());
  const auto& x = a.state();
  const auto& y = b.state();
  EXPECT_TRUE(BitEqual(x.t(), y.t()));
  EXPECT_TRUE(BitEqual(x.alpha(), y.alpha()));
  EXPECT_TRUE(BitEqual(x.q(), y.q()));
  EXPECT_TRUE(BitEqual(x.theta(), y.theta()));
  EXPECT_TRUE(BitEqual(x.mach(), y.mach()));
  EXPECT_TRUE(BitEqual(x.h(), y.h()));
  EXPECT_TRUE(BitEqual(x.delta(), y.delta()));
  EXPECT_TRUE(BitEqual(x.delta_dot(), y.delta_dot()));
  EXPECT_TRUE(BitEqual(x.az(), y.az()));
  EXPECT_TRUE(BitEqual(x.az_ref(), y.az_ref()));
  EXPECT_TRUE(BitEqual(x.x_i(), y.x_i()));
  EXPECT_TRUE(BitEqual(x.az_cmd(), y.az_cmd()));
  EXPECT_EQ(x.step(), y.step());
}

// The columnar form (env.proto, "Columnar batches") of the tests' requests
// and replies, so that one table of cases runs through both forms.
enum class Form { kItems, kColumns };

inline std::string FormName(const ::testing::TestParamInfo<Form>& info) {
  return info.param == Form::kItems ? "Items" : "Columns";
}

template <class T>
std::string Packed(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

template <class T>
T Unpacked(const std::string& bytes, size_t index) {
  T v;
  EXPECT_LE((index + 1) * sizeof(T), bytes.size());
  if ((index + 1) * sizeof(T) <= bytes.size()) {
    std::memcpy(&v, bytes.data() + index * sizeof(T), sizeof(T));
  }
  return v;
}

// Items -> columns: the ids packed; action_dim the first item's action size;
// the actions of every item concatenated (so ragged items give a matrix of
// the wrong size, as a client packing them would).
inline v1::StepRequest ToColumns(const v1::StepRequest& items, bool with_state = true) {
  v1::StepRequest r;
  auto* c = r.mutable_columns();
  std::vector<uint64_t> ids;
  std::vector<double> actions;
  for (const auto& s : items.steps()) {
    ids.push_back(s.episode_id());
    actions.insert(actions.end(), s.action().begin(), s.action().end());
  }
  c->set_episode_ids(Packed(ids));
  c->set_action_dim(items.steps_size() > 0 ? items.steps(0).action_size() : 4);
  c->set_actions(Packed(actions));
  c->set_with_state(with_state);
  return r;
}

// Items -> columns: the ids packed, every item's options as per_episode_options.
inline v1::ResetRequest ToColumns(const v1::ResetRequest& items, bool with_state = true) {
  v1::ResetRequest r;
  auto* c = r.mutable_columns();
  std::vector<uint64_t> ids;
  for (const auto& e : items.episodes()) {
    ids.push_back(e.episode_id());
    *c->add_per_episode_options() = e.options();
  }
  c->set_episode_ids(Packed(ids));
  c->set_with_state(with_state);
  return r;
}

template <class Request>
Request InForm(const Request& items, Form form) {
  return form == Form::kItems ? items : ToColumns(items);
}

// Row `row` of a columnar reply as the EpisodeResult the item form gives
// (state only if the reply has states; seed and options only at reset).
inline v1::EpisodeResult ColumnRow(const v1::ResultColumns& c, int row) {
  v1::EpisodeResult r;
  r.set_episode_id(Unpacked<uint64_t>(c.episode_ids(), row));
  for (uint32_t k = 0; k < c.observation_dim(); ++k) {
    r.add_observation(Unpacked<double>(c.observations(), row * c.observation_dim() + k));
  }
  r.set_reward(Unpacked<double>(c.rewards(), row));
  const uint8_t term = Unpacked<uint8_t>(c.terminated(), row);
  const uint8_t trunc = Unpacked<uint8_t>(c.truncated(), row);
  EXPECT_LE(term, 1);
  EXPECT_LE(trunc, 1);
  r.set_terminated(term != 0);
  r.set_truncated(trunc != 0);
  if (c.state_dim() == 13) {
    const auto at = [&](int k) { return Unpacked<double>(c.states(), row * 13 + k); };
    auto* s = r.mutable_state();
    s->set_t(at(0));
    s->set_alpha(at(1));
    s->set_q(at(2));
    s->set_theta(at(3));
    s->set_mach(at(4));
    s->set_h(at(5));
    s->set_delta(at(6));
    s->set_delta_dot(at(7));
    s->set_az(at(8));
    s->set_az_ref(at(9));
    s->set_x_i(at(10));
    s->set_az_cmd(at(11));
    EXPECT_EQ(at(12), std::floor(at(12)));
    s->set_step(static_cast<uint32_t>(at(12)));
  }
  if (!c.seeds().empty()) r.set_seed(Unpacked<uint64_t>(c.seeds(), row));
  if (row < c.options_size()) *r.mutable_options() = c.options(row);
  return r;
}

// The rows of a reply in the item form, whichever form it came in.
inline std::vector<v1::EpisodeResult> Rows(const google::protobuf::RepeatedPtrField<v1::EpisodeResult>& items,
                                           const v1::ResultColumns& columns, bool columnar) {
  std::vector<v1::EpisodeResult> rows;
  if (columnar) {
    EXPECT_EQ(items.size(), 0) << "a columnar request is answered in columns only";
    EXPECT_EQ(columns.episode_ids().size(), columns.rows() * sizeof(uint64_t));
    for (uint32_t i = 0; i < columns.rows(); ++i) rows.push_back(ColumnRow(columns, static_cast<int>(i)));
  } else {
    EXPECT_EQ(columns.rows(), 0u) << "a per-episode request is answered in items only";
    rows.assign(items.begin(), items.end());
  }
  return rows;
}
inline std::vector<v1::EpisodeResult> Rows(const v1::StepResponse& r, bool columnar) {
  return Rows(r.results(), r.columns(), columnar);
}
inline std::vector<v1::EpisodeResult> Rows(const v1::ResetResponse& r, bool columnar) {
  return Rows(r.episodes(), r.columns(), columnar);
}

}  // namespace aeropilot::env::testing
