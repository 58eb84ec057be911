#include "trainer/env_session.h"

#include <map>
#include <mutex>

namespace aeropilot::trainer {

namespace {

// Sessions of one process to the same target (and security) share one
// round_robin channel. A target that resolves to several addresses
// (dns:///env-server:50051: one A record per replica) then gets each new
// Session stream on the next replica, so the workers spread out. With a
// channel per session every stream goes wherever that channel connected
// first (docs/deploy.md: 6 streams over 3 replicas went [1, 0, 5], [0, 4, 2];
// shared, with the settle below, they reach all three). With one address
// this is pick_first. The channel lives while a session holds it: when all
// let go, the next Open gets a fresh one. `*created` tells whether this call made the channel.
absl::StatusOr<std::shared_ptr<grpc::Channel>> SharedChannel(
    const std::string& target, const rpc::ClientSecurityOptions& security,
    const grpc::ChannelArguments& args, bool* created) {
  static std::mutex mu;
  static std::map<std::string, std::weak_ptr<grpc::Channel>> channels;
  const std::string key = target + '\n' + (security.tls ? "tls" : "-") + '\n' + security.tls_ca_file +
                          '\n' + security.tls_cert_file + '\n' + security.tls_key_file + '\n' +
                          security.tls_server_name + '\n' + security.auth_token + '\n' +
                          security.auth_token_file;
  std::lock_guard lock(mu);
  *created = false;
  if (auto existing = channels[key].lock()) return existing;
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      rpc::CreateClientChannel(target, security, args);
  if (channel.ok()) channels[key] = *channel;
  *created = channel.ok();
  return channel;
}

// A round_robin channel is READY as soon as its first address is; picks made
// before the other connections are up all land there. The trainer opens its
// workers' streams back to back (measured: all 6 streams on one of 3
// replicas), so a new channel first gives the other addresses this long.
// It must be a wait on the channel, not a sleep: with the synchronous API the
// other handshakes only progress while some thread polls the channel
// (GRPC_TRACE=round_robin showed them READY just after the picks).
constexpr std::chrono::milliseconds kSettleAfterFirstConnect{200};

}  // namespace

EnvSession::EnvSession(std::string target, rpc::ClientSecurityOptions security)
    : target_(std::move(target)), security_(std::move(security)) {}

EnvSession::~EnvSession() { Close(); }

absl::Status EnvSession::Open(std::chrono::milliseconds timeout) {
  Close();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  // Short reconnect backoff: a shared channel in backoff must not delay reconnects.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  args.SetLoadBalancingPolicyName("round_robin");
  bool created = false;
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      SharedChannel(target_, security_, args, &created);
  if (!channel.ok()) return channel.status();
  channel_ = *std::move(channel);
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + timeout)) {
    channel_.reset();
    return absl::UnavailableError("cannot connect to " + target_);
  }
  if (created) {
    // Returns at the deadline (the state stays READY), polling meanwhile.
    channel_->WaitForStateChange(GRPC_CHANNEL_READY,
                                 std::chrono::system_clock::now() + kSettleAfterFirstConnect);
  }
  stub_ = v1::EnvService::NewStub(channel_);
  context_ = std::make_unique<grpc::ClientContext>();
  stream_ = stub_->Session(context_.get());
  if (!stream_) return absl::UnavailableError("cannot open a Session stream on " + target_);
  return absl::OkStatus();
}

absl::Status EnvSession::Broken(const std::string& what, absl::StatusCode code) {
  std::string message = what + " on " + target_;
  // No TryCancel here: after a failed Read or Write the call is over and
  // Finish returns its real status (UNAUTHENTICATED, UNAVAILABLE, ...); a
  // cancel first would replace it with CANCELLED.
  if (stream_) {
    grpc::Status status = stream_->Finish();
    if (!status.ok()) message += " (" + status.error_message() + ")";
  }
  stream_.reset();
  context_.reset();
  return absl::Status(code, message);
}

absl::Status EnvSession::Send(v1::SessionRequest* request) {
  if (!stream_) return absl::UnavailableError("no open stream to " + target_);
  request->set_request_id(next_request_id_++);
  if (!stream_->Write(*request)) return Broken("stream write failed");
  return absl::OkStatus();
}

absl::Status EnvSession::Receive(v1::SessionResponse* response) {
  if (!stream_) return absl::UnavailableError("no open stream to " + target_);
  if (!stream_->Read(response)) return Broken("stream closed by the server");
  return absl::OkStatus();
}

absl::Status EnvSession::Call(v1::SessionRequest* request, v1::SessionResponse* response) {
  if (absl::Status s = Send(request); !s.ok()) return s;
  if (absl::Status s = Receive(response); !s.ok()) return s;
  if (response->request_id() != request->request_id()) {
    if (context_) context_->TryCancel();  // the stream is alive: end it before Finish
    return Broken("response id " + std::to_string(response->request_id()) + " for request " +
                      std::to_string(request->request_id()),
                  absl::StatusCode::kInternal);
  }
  // google.rpc codes are absl's.
  if (response->has_error())
    return absl::Status(static_cast<absl::StatusCode>(response->error().code()), response->error().message());
  return absl::OkStatus();
}

void EnvSession::Close() {
  if (stream_) {
    stream_->WritesDone();
    context_->TryCancel();
    stream_->Finish();
  }
  stream_.reset();
  context_.reset();
  stub_.reset();
  channel_.reset();
}

}  // namespace aeropilot::trainer
