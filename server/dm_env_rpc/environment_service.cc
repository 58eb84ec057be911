#include "server/dm_env_rpc/environment_service.h"

#include <spdlog/spdlog.h>

#include "server/dm_env_rpc/environment_stream.h"

namespace aeropilot::dm_env_rpc {
namespace {

// One Process stream: read a request, answer it, write the answer, read the
// next. At most one read or one write is outstanding, so the callbacks never
// overlap and the stream's state needs no lock. The stream's worlds are freed
// before the status goes out, so a client that sees the stream end also sees
// its episodes gone.
class ProcessReactor final
    : public grpc::ServerBidiReactor<proto::EnvironmentRequest, proto::EnvironmentResponse> {
 public:
  explicit ProcessReactor(env::EnvCore* core) : stream_(*core) { StartRead(&request_); }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the client is done sending (or gone)
      stream_.End();
      Finish(grpc::Status::OK);
      return;
    }
    response_.Clear();
    stream_.Answer(request_, &response_);
    StartWrite(&response_);
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      stream_.End();
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "stream broken"));
      return;
    }
    request_.Clear();
    StartRead(&request_);
  }

  void OnCancel() override { spdlog::debug("dm_env_rpc stream cancelled"); }

  void OnDone() override { delete this; }

 private:
  EnvironmentStream stream_;
  proto::EnvironmentRequest request_;
  proto::EnvironmentResponse response_;
};

}  // namespace

grpc::ServerBidiReactor<proto::EnvironmentRequest, proto::EnvironmentResponse>*
EnvironmentService::Process(grpc::CallbackServerContext*) {
  return new ProcessReactor(core_);
}

std::unique_ptr<grpc::Service> MakeEnvironmentService(env::EnvCore* core) {
  return std::make_unique<EnvironmentService>(core);
}

}  // namespace aeropilot::dm_env_rpc
