#include "rpc/call_admission.h"

#include <cstring>
#include <string>
#include <unordered_map>

#include <grpc/grpc.h>
#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>

#include <google/protobuf/message.h>

#include "absl/synchronization/mutex.h"

namespace aeropilot::rpc {

using grpc::experimental::InterceptionHookPoints;
using grpc::experimental::InterceptorBatchMethods;
using grpc::experimental::ServerRpcInfo;

class CallAdmission::State {
 public:
  explicit State(const ServerLimits& limits) : limits_(limits) {}

  // Counts a new call on connection `peer`; "" if admitted, else the
  // refusal's message.
  std::string Admit(bool watch, const std::string& peer) {
    absl::MutexLock lock(&mu_);
    if (auto it = unsent_.find(peer); it != unsent_.end() && it->second.blocked) {
      ++counts_.refused_calls;
      return "this connection has " + std::to_string(it->second.bytes) +
             " bytes of responses it has not read and was refused one "
             "(--max-unsent-bytes-per-connection / --max-unsent-bytes): read them first";
    }
    if (counts_.live_calls >= limits_.max_calls) {
      ++counts_.refused_calls;
      return "server busy: " + std::to_string(limits_.max_calls) +
             " calls are live (--max-calls); retry later";
    }
    if (watch && counts_.live_health_watches >= limits_.max_health_watches) {
      ++counts_.refused_calls;
      return std::to_string(limits_.max_health_watches) +
             " health Watch streams are live (--max-health-watches); use Check, or retry later";
    }
    ++counts_.live_calls;
    if (watch) ++counts_.live_health_watches;
    return "";
  }

  void Release(bool watch) {
    absl::MutexLock lock(&mu_);
    --counts_.live_calls;
    if (watch) --counts_.live_health_watches;
  }

  // Reserves `bytes` of unsent response on connection `peer`; "" if they
  // fit both bounds, else the refusal's message.
  std::string Reserve(const std::string& peer, uint64_t bytes) {
    absl::MutexLock lock(&mu_);
    Unsent& entry = unsent_[peer];
    uint64_t& on_connection = entry.bytes;
    std::string refusal;
    if (on_connection + bytes > limits_.max_unsent_bytes_per_connection) {
      refusal = "response of " + std::to_string(bytes) + " bytes not sent: this connection has " +
                std::to_string(on_connection) +
                " bytes of responses it has not read (--max-unsent-bytes-per-connection " +
                std::to_string(limits_.max_unsent_bytes_per_connection) + ")";
    } else if (counts_.unsent_bytes + bytes > limits_.max_unsent_bytes) {
      refusal = "response of " + std::to_string(bytes) + " bytes not sent: clients have " +
                std::to_string(counts_.unsent_bytes) +
                " bytes of responses they have not read (--max-unsent-bytes " +
                std::to_string(limits_.max_unsent_bytes) + ")";
    }
    if (!refusal.empty()) {
      // Until it reads what it has, the connection's new calls are refused
      // before their handlers run (no work for a client that does not read).
      if (on_connection == 0) {
        unsent_.erase(peer);
      } else {
        entry.blocked = true;
      }
      ++counts_.refused_responses;
      return refusal;
    }
    on_connection += bytes;
    counts_.unsent_bytes += bytes;
    return "";
  }

  void Unreserve(const std::string& peer, uint64_t bytes) {
    absl::MutexLock lock(&mu_);
    auto it = unsent_.find(peer);
    if (it != unsent_.end() && (it->second.bytes -= bytes) == 0) unsent_.erase(it);
    counts_.unsent_bytes -= bytes;
  }

  Counts counts() const {
    absl::MutexLock lock(&mu_);
    return counts_;
  }

 private:
  const ServerLimits limits_;
  mutable absl::Mutex mu_;
  Counts counts_ ABSL_GUARDED_BY(mu_);
  struct Unsent {
    uint64_t bytes = 0;
    bool blocked = false;  // a response was refused and bytes are still unread
  };
  std::unordered_map<std::string, Unsent> unsent_ ABSL_GUARDED_BY(mu_);
};

namespace {

constexpr char kHealthWatch[] = "/grpc.health.v1.Health/Watch";

class AdmissionInterceptor final : public grpc::experimental::Interceptor {
 public:
  AdmissionInterceptor(std::shared_ptr<CallAdmission::State> state, ServerRpcInfo* info)
      : state_(std::move(state)),
        info_(info),
        watch_(info->method() != nullptr && std::strcmp(info->method(), kHealthWatch) == 0),
        counts_bytes_(info->type() == ServerRpcInfo::Type::UNARY ||
                      info->type() == ServerRpcInfo::Type::SERVER_STREAMING),
        // The servers' own services are generated code sending their
        // protobuf::Message response types; gRPC's built-in ones ("/grpc.":
        // health sends a upb-encoded ByteBuffer in 1.51) are not assumed to.
        protobuf_responses_(info->method() != nullptr &&
                            std::strncmp(info->method(), "/grpc.", 6) != 0) {
    peer_ = info->server_context()->peer();
    refusal_ = state_->Admit(watch_, peer_);
    admitted_ = refusal_.empty();
  }

  ~AdmissionInterceptor() override {
    if (reserved_ != 0) state_->Unreserve(peer_, reserved_);
    if (admitted_) state_->Release(watch_);
  }

  void Intercept(InterceptorBatchMethods* methods) override {
    if (!refusal_.empty() && !cancelled_) Cancel();
    if (counts_bytes_ && !cancelled_) {
      if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_SEND_MESSAGE) &&
          reserved_ != 0) {
        state_->Unreserve(peer_, reserved_);
        reserved_ = 0;
      }
      if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_MESSAGE)) {
        Reserve(methods);
      }
    }
    methods->Proceed();
  }

 private:
  // What a response holds until it is written: its serialized bytes and the
  // message it was built from (a 4096-episode Reset: 1 MB on the wire, about
  // 4 MB in memory), which the call keeps until it ends.
  void Reserve(InterceptorBatchMethods* methods) {
    uint64_t in_memory = 0;
    if (const void* unserialized = methods->GetSendMessage();
        unserialized != nullptr && protobuf_responses_) {
      in_memory = static_cast<const google::protobuf::Message*>(unserialized)->SpaceUsedLong();
    }
    grpc::ByteBuffer* message = methods->GetSerializedSendMessage();
    if (message == nullptr) return;
    const uint64_t bytes = message->Length() + in_memory;
    refusal_ = state_->Reserve(peer_, bytes);
    if (refusal_.empty()) {
      reserved_ += bytes;
    } else {
      Cancel();
    }
  }

  // Ends the call with RESOURCE_EXHAUSTED: gRPC sends the status as trailers
  // (a call cancelled with a status, not a bare RST_STREAM).
  void Cancel() {
    cancelled_ = true;
    grpc_call_cancel_with_status(info_->server_context()->c_call(),
                                 GRPC_STATUS_RESOURCE_EXHAUSTED, refusal_.c_str(), nullptr);
  }

  const std::shared_ptr<CallAdmission::State> state_;
  ServerRpcInfo* const info_;
  const bool watch_;
  const bool counts_bytes_;
  const bool protobuf_responses_;
  bool admitted_ = false;
  bool cancelled_ = false;
  std::string refusal_;
  std::string peer_;
  uint64_t reserved_ = 0;
};

class AdmissionInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit AdmissionInterceptorFactory(std::shared_ptr<CallAdmission::State> state)
      : state_(std::move(state)) {}

  grpc::experimental::Interceptor* CreateServerInterceptor(ServerRpcInfo* info) override {
    return new AdmissionInterceptor(state_, info);
  }

 private:
  const std::shared_ptr<CallAdmission::State> state_;
};

}  // namespace

CallAdmission::CallAdmission(const ServerLimits& limits)
    : state_(std::make_shared<State>(limits)) {}

CallAdmission::~CallAdmission() = default;

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
CallAdmission::MakeInterceptorFactory() {
  return std::make_unique<AdmissionInterceptorFactory>(state_);
}

CallAdmission::Counts CallAdmission::counts() const { return state_->counts(); }

}  // namespace aeropilot::rpc
