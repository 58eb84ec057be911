#include "server/env/env_service.h"

#include <deque>
#include <memory>
#include <mutex>
#include <vector>

#include <spdlog/spdlog.h>

#include "metrics/rejections.h"
#include "server/env/grpc_status.h"
#include "server/env/session_expiry.h"

namespace aeropilot::env {
namespace {

// The reactor of one unary call: finish at once with the status.
grpc::ServerUnaryReactor* FinishWith(grpc::CallbackServerContext* context, grpc::Status status) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(std::move(status));
  return reactor;
}

// Where a Session message answered with an error is counted (metrics/).
constexpr const char* kSessionPath = "/aeropilot.v1.EnvService/Session";

// Logs a rejected call and answers it with gRPC's status.
grpc::Status Answered(const char* rpc, const absl::Status& status) {
  if (!status.ok()) {
    spdlog::debug("{} rejected: code {} {}", rpc, static_cast<int>(status.code()),
                  std::string(status.message()));
  }
  return ToGrpcStatus(status);
}

// The client a call comes from, for fair scheduling: its connection.
TenantId TenantOf(const grpc::CallbackServerContext* context) {
  return std::hash<std::string>{}(context->peer());
}

// Items in a request (either form), a lower bound of its work in substeps.
int64_t Rows(const v1::StepRequest& r) {
  return r.steps_size() + static_cast<int64_t>(r.columns().episode_ids().size() / 8);
}
int64_t Rows(const v1::ResetRequest& r) {
  return (r.episodes_size() + static_cast<int64_t>(r.columns().episode_ids().size() / 8)) *
         static_cast<int64_t>(kResetItemSubsteps);
}
int64_t Rows(const v1::CloseRequest&) { return 0; }  // no stepping
int64_t Rows(const v1::SessionRequest& r) {
  switch (r.kind_case()) {
    case v1::SessionRequest::kStep: return Rows(r.step());
    case v1::SessionRequest::kReset: return Rows(r.reset());
    default: return 0;
  }
}

// Certainly over the inline budget: not worth trying on gRPC's thread.
bool SurelyHeavy(const EnvCore& core, int64_t rows) {
  return static_cast<uint64_t>(rows) > core.config().inline_substeps;
}

// A unary call answered from a runner thread.
class RunnerReactor final : public grpc::ServerUnaryReactor {
 public:
  void OnDone() override { delete this; }
};

// Reset / Step: light requests are answered here, on gRPC's thread; heavy
// ones (work over the inline budget) go to a runner, in turn with other
// clients, so gRPC's threads (and health checks) never wait on stepping.
template <class Request, class Response>
grpc::ServerUnaryReactor* Serve(
    const char* rpc, EnvCore* core, grpc::CallbackServerContext* context,
    const Request* request, Response* response,
    absl::Status (EnvCore::*method)(const Request&, Caller&, Response*)) {
  Caller caller;  // the unary owner
  caller.work.deadline = context->deadline();
  caller.work.may_defer = true;
  if (!SurelyHeavy(*core, Rows(*request))) {
    const absl::Status status = (core->*method)(*request, caller, response);
    if (!IsDeferred(status)) return FinishWith(context, Answered(rpc, status));
    response->Clear();
  }
  caller.work.may_defer = false;
  caller.work.tenant = TenantOf(context);
  auto* reactor = new RunnerReactor;
  core->scheduler().Submit(caller.work.tenant, [=]() mutable {
    reactor->Finish(Answered(rpc, (core->*method)(*request, caller, response)));
  });
  return reactor;
}

// A response on its own arena, reused for the next response once written.
struct Outgoing {
  Outgoing() : arena(MessageArenaOptions()) { Renew(); }
  void Renew() {
    arena.Reset();
    message = google::protobuf::Arena::CreateMessage<v1::SessionResponse>(&arena);
  }
  google::protobuf::Arena arena;
  v1::SessionResponse* message = nullptr;
};

// One Session stream. Messages are processed one at a time in arrival order
// (a read is started only after the previous message was answered), so the
// stream's Caller needs no lock; responses queue up and are written in order
// while the next message is read and processed. The queue is bounded: reading
// pauses while kMaxQueued responses wait for the client. Requests and
// responses live on arenas that are reset per message. Light messages are
// answered on gRPC's thread; heavy ones on a runner (FairScheduler). A
// stream idle too long (SessionExpiry) is finished and its episodes freed.
class SessionReactor final
    : public grpc::ServerBidiReactor<v1::SessionRequest, v1::SessionResponse>,
      public ExpirableSession {
 public:
  SessionReactor(EnvCore* core, SessionExpiry* expiry, TenantId tenant)
      : core_(core), expiry_(expiry), request_arena_(MessageArenaOptions()) {
    core_->OpenSession(&caller_);
    caller_.work.tenant = tenant;
    caller_.work.may_defer = true;
    idle_since_ns_ = NowNs();
    NewRequest();
    expiry_->Add(this);
    StartRead(request_);
  }

  void OnReadDone(bool ok) override {
    std::unique_ptr<Outgoing> response;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!ok || finished_) {
        reads_done_ = true;
        MaybeFinishLocked();
        return;
      }
      processing_ = true;
      if (spare_.empty()) {
        response = std::make_unique<Outgoing>();
      } else {
        response = std::move(spare_.back());
        spare_.pop_back();
      }
    }
    if (SurelyHeavy(*core_, Rows(*request_)) ||
        !AnswerSessionRequest(*core_, caller_, *request_, response->message)) {
      Outgoing* r = response.release();
      core_->scheduler().Submit(caller_.work.tenant, [this, r] {
        caller_.work.may_defer = false;
        AnswerSessionRequest(*core_, caller_, *request_, r->message);
        caller_.work.may_defer = true;
        Deliver(std::unique_ptr<Outgoing>(r));
      });
      return;
    }
    Deliver(std::move(response));
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    Recycle(std::move(queue_.front()));
    queue_.pop_front();
    writing_ = false;
    if (!ok) {
      // The stream is broken (client gone or cancelled): stop writing. The
      // pending read fails too, or already has.
      write_failed_ = true;
      queue_.clear();
      if (read_paused_) {
        read_paused_ = false;
        reads_done_ = true;
      }
      MaybeFinishLocked();
      return;
    }
    if (!queue_.empty()) {
      writing_ = true;
      StartWrite(queue_.front()->message);
    }
    if (read_paused_ && queue_.size() < kMaxQueued) {
      read_paused_ = false;
      StartRead(request_);
    }
    if (queue_.empty() && !processing_) idle_since_ns_ = NowNs();
    MaybeFinishLocked();
  }

  void OnCancel() override { spdlog::debug("session {} cancelled", caller_.owner); }

  void OnDone() override {
    expiry_->Remove(this);
    EndSession();  // if the stream ended without MaybeFinishLocked
    delete this;
  }

  bool EndIfIdleSince(int64_t cutoff_ns) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_ || processing_ || writing_ || read_paused_ || reads_done_ ||
        idle_since_ns_ >= cutoff_ns) {
      return false;
    }
    finished_ = true;  // the pending read completes with ok=false, answering nothing
    EndSession();
    return true;
  }

  void FinishExpired(const grpc::Status& status) override { Finish(status); }

 private:
  static constexpr size_t kMaxQueued = 8;

  // Queues an answered message's response and reads the next message.
  void Deliver(std::unique_ptr<Outgoing> response) {
    NewRequest();  // frees the answered request's memory
    std::lock_guard<std::mutex> lock(mu_);
    processing_ = false;
    if (write_failed_) {
      // The client went away while this was processed: answer nothing more.
      reads_done_ = true;
      MaybeFinishLocked();
      return;
    }
    queue_.push_back(std::move(response));
    if (!writing_) {
      writing_ = true;
      StartWrite(queue_.front()->message);
    }
    if (queue_.size() < kMaxQueued) {
      StartRead(request_);
    } else {
      read_paused_ = true;
    }
  }

  // Frees the stream's episodes. Runs once no message is being processed
  // (reads are done), before the status goes out, so a client that sees the
  // stream end also sees its episodes gone.
  void EndSession() {
    if (ended_) return;
    ended_ = true;
    const size_t n = caller_.episodes.size();
    core_->EndSession(caller_);
    spdlog::debug("session {} ended, {} episodes freed", caller_.owner, n);
  }

  void MaybeFinishLocked() {
    if (finished_ || writing_ || !reads_done_ || processing_) return;
    finished_ = true;
    EndSession();
    Finish(write_failed_ ? grpc::Status(grpc::StatusCode::CANCELLED, "stream broken")
                         : grpc::Status::OK);
  }

  void NewRequest() {
    request_arena_.Reset();
    request_ = google::protobuf::Arena::CreateMessage<v1::SessionRequest>(&request_arena_);
  }

  // Keeps a few written responses' arenas for reuse.
  void Recycle(std::unique_ptr<Outgoing> r) {
    if (spare_.size() < 2) {
      r->Renew();
      spare_.push_back(std::move(r));
    }
  }

  EnvCore* core_;
  SessionExpiry* expiry_;
  Caller caller_;  // used by the processing of one message at a time
  google::protobuf::Arena request_arena_;
  v1::SessionRequest* request_ = nullptr;  // on request_arena_, being read or processed
  std::mutex mu_;
  std::deque<std::unique_ptr<Outgoing>> queue_;  // [0] is being written
  std::vector<std::unique_ptr<Outgoing>> spare_;
  int64_t idle_since_ns_ = 0;  // when it last had nothing to do
  bool processing_ = false;    // a message is being answered
  bool writing_ = false;
  bool reads_done_ = false;
  bool read_paused_ = false;
  bool write_failed_ = false;
  bool finished_ = false;
  bool ended_ = false;
};

}  // namespace

bool AnswerSessionRequest(EnvCore& core, Caller& caller, const v1::SessionRequest& request,
                          v1::SessionResponse* response) {
  response->set_request_id(request.request_id());
  absl::Status status;
  switch (request.kind_case()) {
    case v1::SessionRequest::kReset:
      status = core.Reset(request.reset(), caller, response->mutable_reset());
      break;
    case v1::SessionRequest::kStep:
      status = core.Step(request.step(), caller, response->mutable_step());
      break;
    case v1::SessionRequest::kClose:
      status = core.Close(request.close(), caller, response->mutable_close());
      break;
    case v1::SessionRequest::kSpec:
      *response->mutable_spec() = core.spec();
      break;
    case v1::SessionRequest::KIND_NOT_SET:
      status = absl::InvalidArgumentError("kind: not set (send one of reset, step, close, spec)");
      break;
  }
  if (IsDeferred(status)) {
    response->Clear();
    return false;
  }
  if (!status.ok()) {
    const grpc::Status answer = Answered("Session", status);
    metrics::CountRejectedInStream(kSessionPath, answer.error_code(), answer.error_message());
    auto* error = response->mutable_error();  // replaces any partial answer
    error->set_code(static_cast<int32_t>(answer.error_code()));
    error->set_message(answer.error_message());
  }
  return true;
}

google::protobuf::ArenaOptions MessageArenaOptions() {
  google::protobuf::ArenaOptions options;
  options.start_block_size = 16 << 10;
  options.max_block_size = 1 << 20;
  return options;
}

EnvServiceImpl::EnvServiceImpl(EnvCore* core)
    : core_(core),
      expiry_(core->config().limits.session_idle_timeout_s,
              core->config().limits.session_reclaim_idle_s) {
  core_->SetSessionReclaimer([this] { return expiry_.Reclaim(); });
  SetMessageAllocatorFor_Reset(&reset_allocator_);
  SetMessageAllocatorFor_Step(&step_allocator_);
}

grpc::ServerUnaryReactor* EnvServiceImpl::GetSpec(grpc::CallbackServerContext* context,
                                                  const v1::GetSpecRequest*,
                                                  v1::GetSpecResponse* response) {
  *response = core_->spec();
  return FinishWith(context, grpc::Status::OK);
}

grpc::ServerUnaryReactor* EnvServiceImpl::Reset(grpc::CallbackServerContext* context,
                                                const v1::ResetRequest* request,
                                                v1::ResetResponse* response) {
  return Serve("Reset", core_, context, request, response, &EnvCore::Reset);
}

grpc::ServerUnaryReactor* EnvServiceImpl::Step(grpc::CallbackServerContext* context,
                                               const v1::StepRequest* request,
                                               v1::StepResponse* response) {
  return Serve("Step", core_, context, request, response, &EnvCore::Step);
}

grpc::ServerUnaryReactor* EnvServiceImpl::Close(grpc::CallbackServerContext* context,
                                                const v1::CloseRequest* request,
                                                v1::CloseResponse* response) {
  return Serve("Close", core_, context, request, response, &EnvCore::Close);
}

grpc::ServerUnaryReactor* EnvServiceImpl::Stats(grpc::CallbackServerContext* context,
                                                const v1::StatsRequest*,
                                                v1::StatsResponse* response) {
  core_->Stats(response);
  return FinishWith(context, grpc::Status::OK);
}

grpc::ServerBidiReactor<v1::SessionRequest, v1::SessionResponse>* EnvServiceImpl::Session(
    grpc::CallbackServerContext* context) {
  return new SessionReactor(core_, &expiry_, TenantOf(context));
}

}  // namespace aeropilot::env
