#include "server/env/env_service.h"

#include <deque>
#include <memory>
#include <mutex>
#include <vector>

#include <spdlog/spdlog.h>

#include "metrics/rejections.h"
#include "server/env/grpc_status.h"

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
// responses live on arenas that are reset per message.
class SessionReactor final
    : public grpc::ServerBidiReactor<v1::SessionRequest, v1::SessionResponse> {
 public:
  explicit SessionReactor(EnvCore* core)
      : core_(core), request_arena_(MessageArenaOptions()) {
    core_->OpenSession(&caller_);
    NewRequest();
    StartRead(request_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      std::lock_guard<std::mutex> lock(mu_);
      reads_done_ = true;
      MaybeFinishLocked();
      return;
    }
    std::unique_ptr<Outgoing> response = TakeResponse();
    AnswerSessionRequest(*core_, caller_, *request_, response->message);
    NewRequest();  // frees the answered request's memory
    std::lock_guard<std::mutex> lock(mu_);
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
    MaybeFinishLocked();
  }

  void OnCancel() override { spdlog::debug("session {} cancelled", caller_.owner); }

  void OnDone() override {
    EndSession();  // if the stream ended without MaybeFinishLocked
    delete this;
  }

 private:
  static constexpr size_t kMaxQueued = 8;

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
    if (finished_ || writing_ || !reads_done_) return;
    finished_ = true;
    EndSession();
    Finish(write_failed_ ? grpc::Status(grpc::StatusCode::CANCELLED, "stream broken")
                         : grpc::Status::OK);
  }

  void NewRequest() {
    request_arena_.Reset();
    request_ = google::protobuf::Arena::CreateMessage<v1::SessionRequest>(&request_arena_);
  }

  std::unique_ptr<Outgoing> TakeResponse() {
    std::lock_guard<std::mutex> lock(mu_);
    if (spare_.empty()) return std::make_unique<Outgoing>();
    auto r = std::move(spare_.back());
    spare_.pop_back();
    return r;
  }

  // Keeps a few written responses' arenas for reuse.
  void Recycle(std::unique_ptr<Outgoing> r) {
    if (spare_.size() < 2) {
      r->Renew();
      spare_.push_back(std::move(r));
    }
  }

  EnvCore* core_;
  Caller caller_;  // used by the processing of one message at a time
  google::protobuf::Arena request_arena_;
  v1::SessionRequest* request_ = nullptr;  // on request_arena_, being read or processed
  std::mutex mu_;
  std::deque<std::unique_ptr<Outgoing>> queue_;  // [0] is being written
  std::vector<std::unique_ptr<Outgoing>> spare_;
  bool writing_ = false;
  bool reads_done_ = false;
  bool read_paused_ = false;
  bool write_failed_ = false;
  bool finished_ = false;
  bool ended_ = false;
};

}  // namespace

void AnswerSessionRequest(EnvCore& core, Caller& caller, const v1::SessionRequest& request,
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
  if (!status.ok()) {
    const grpc::Status answer = Answered("Session", status);
    metrics::CountRejectedInStream(kSessionPath, answer.error_code(), answer.error_message());
    auto* error = response->mutable_error();  // replaces any partial answer
    error->set_code(static_cast<int32_t>(answer.error_code()));
    error->set_message(answer.error_message());
  }
}

google::protobuf::ArenaOptions MessageArenaOptions() {
  google::protobuf::ArenaOptions options;
  options.start_block_size = 16 << 10;
  options.max_block_size = 1 << 20;
  return options;
}

EnvServiceImpl::EnvServiceImpl(EnvCore* core) : core_(core) {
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
  return FinishWith(context,
                    Answered("Reset", core_->Reset(*request, core_->unary_caller(), response)));
}

grpc::ServerUnaryReactor* EnvServiceImpl::Step(grpc::CallbackServerContext* context,
                                               const v1::StepRequest* request,
                                               v1::StepResponse* response) {
  return FinishWith(context,
                    Answered("Step", core_->Step(*request, core_->unary_caller(), response)));
}

grpc::ServerUnaryReactor* EnvServiceImpl::Close(grpc::CallbackServerContext* context,
                                                const v1::CloseRequest* request,
                                                v1::CloseResponse* response) {
  return FinishWith(context,
                    Answered("Close", core_->Close(*request, core_->unary_caller(), response)));
}

grpc::ServerUnaryReactor* EnvServiceImpl::Stats(grpc::CallbackServerContext* context,
                                                const v1::StatsRequest*,
                                                v1::StatsResponse* response) {
  core_->Stats(response);
  return FinishWith(context, grpc::Status::OK);
}

grpc::ServerBidiReactor<v1::SessionRequest, v1::SessionResponse>* EnvServiceImpl::Session(
    grpc::CallbackServerContext*) {
  return new SessionReactor(core_);
}

}  // namespace aeropilot::env
