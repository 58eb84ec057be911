#include "bench/load_client.h"

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>

#include <algorithm>
#include <utility>

namespace aeropilot::bench {
namespace {

// Gains of SPEC's constant-gain baseline: stable over most of the envelope,
// so episodes run their 200 steps and the server sees realistic work.
constexpr double kGains[4] = {1.2, 0.01, 5.0, -0.25};

}  // namespace

LoadClient::LoadClient(LoadClientConfig config) : config_(std::move(config)) {}

LoadClient::~LoadClient() {
  if (stream_context_) stream_context_->TryCancel();
}

bool LoadClient::Fail(const std::string& what) {
  ++result_.errors;
  if (result_.first_error.empty()) result_.first_error = what;
  return false;
}

bool LoadClient::Open() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  // One TCP connection per client, as 16 separate processes would have.
  args.SetInt("aeropilot.load_client", config_.client_index);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      rpc::CreateClientChannel(config_.target, config_.security, args);
  if (!channel.ok()) return Fail(std::string(channel.status().message()));
  channel_ = *std::move(channel);
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + config_.rpc_deadline)) {
    return Fail("cannot connect to " + config_.target);
  }
  stub_ = v1::EnvService::NewStub(channel_);
  if (config_.api == LoadApi::kSession) {
    stream_context_ = std::make_unique<grpc::ClientContext>();
    stream_ = stub_->Session(stream_context_.get());
    if (!stream_) return Fail("cannot open a Session stream");
  }
  return true;
}

bool LoadClient::Exchange(v1::SessionRequest& request, v1::SessionResponse* response) {
  if (config_.api == LoadApi::kSession) {
    request.set_request_id(next_request_id_++);
    if (!stream_->Write(request) || !stream_->Read(response)) {
      return Fail("Session stream broke: " + stream_->Finish().error_message());
    }
    if (response->has_error()) {
      return Fail("in-band error " + std::to_string(response->error().code()) + ": " +
                  response->error().message());
    }
    if (response->request_id() != request.request_id()) return Fail("request_id mismatch");
    return true;
  }
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + config_.rpc_deadline);
  grpc::Status status;
  switch (request.kind_case()) {
    case v1::SessionRequest::kReset:
      status = stub_->Reset(&context, request.reset(), response->mutable_reset());
      break;
    case v1::SessionRequest::kStep:
      status = stub_->Step(&context, request.step(), response->mutable_step());
      break;
    case v1::SessionRequest::kClose:
      status = stub_->Close(&context, request.close(), response->mutable_close());
      break;
    default:
      return Fail("unsupported request kind");
  }
  if (!status.ok()) {
    return Fail("status " + std::to_string(status.error_code()) + ": " + status.error_message());
  }
  return true;
}

bool LoadClient::CreateEpisodes() {
  episode_ids_.clear();
  v1::SessionRequest request;
  v1::SessionResponse response;
  for (int first = 0; first < config_.episodes; first += config_.batch) {
    request.Clear();
    const int n = std::min(config_.batch, config_.episodes - first);
    for (int i = 0; i < n; ++i) {
      auto* item = request.mutable_reset()->add_episodes();
      item->mutable_options()->set_seed(config_.seed * 1'000'000 + first + i);
    }
    if (!Exchange(request, &response)) return false;
    if (response.reset().episodes_size() != n) return Fail("Reset answered the wrong count");
    for (const auto& e : response.reset().episodes()) episode_ids_.push_back(e.episode_id());
  }
  return true;
}

void LoadClient::StepUntil(std::chrono::steady_clock::time_point stop_at) {
  const int batches = (static_cast<int>(episode_ids_.size()) + config_.batch - 1) / config_.batch;
  v1::SessionRequest step;
  v1::SessionRequest reset;
  v1::SessionResponse response;
  for (int b = 0; std::chrono::steady_clock::now() < stop_at && batches > 0;
       b = (b + 1) % batches) {
    const size_t first = static_cast<size_t>(b) * config_.batch;
    const size_t last = std::min(episode_ids_.size(), first + config_.batch);
    step.Clear();
    for (size_t i = first; i < last; ++i) {
      auto* item = step.mutable_step()->add_steps();
      item->set_episode_id(episode_ids_[i]);
      for (double g : kGains) item->add_action(g);
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (!Exchange(step, &response)) return;
    const auto t1 = std::chrono::steady_clock::now();
    result_.step_latency_us.push_back(
        std::chrono::duration<float, std::micro>(t1 - t0).count());
    ++result_.step_requests;
    result_.env_steps += last - first;

    reset.Clear();
    for (const auto& r : response.step().results()) {
      if (r.terminated() || r.truncated()) {
        reset.mutable_reset()->add_episodes()->set_episode_id(r.episode_id());
      }
    }
    if (reset.reset().episodes_size() > 0) {
      if (!Exchange(reset, &response)) return;
      result_.episodes_reset += reset.reset().episodes_size();
    }
  }
}

bool LoadClient::CloseEpisodes() {
  v1::SessionRequest request;
  v1::SessionResponse response;
  for (size_t first = 0; first < episode_ids_.size(); first += config_.batch) {
    request.Clear();
    const size_t last = std::min(episode_ids_.size(), first + config_.batch);
    for (size_t i = first; i < last; ++i) request.mutable_close()->add_episode_ids(episode_ids_[i]);
    if (!Exchange(request, &response)) return false;
    if (response.close().closed() != last - first) return Fail("Close closed the wrong count");
  }
  episode_ids_.clear();
  if (stream_) {
    stream_->WritesDone();
    const grpc::Status status = stream_->Finish();
    stream_.reset();
    stream_context_.reset();
    if (!status.ok()) return Fail("Session ended with " + status.error_message());
  }
  return true;
}

}  // namespace aeropilot::bench
