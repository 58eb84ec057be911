// Server-wide bounds on calls, checked by a server interceptor on every call
// of every service (the default health service and reflection included):
//
// - live calls: at most `max_calls`, of which at most `max_health_watches`
//   grpc.health.v1.Health/Watch streams (callable without a token, so a
//   flood of them must not crowd out the service). A call past either bound
//   is cancelled before its handler reads anything, with RESOURCE_EXHAUSTED
//   naming the flag; HTTP/2 alone bounds streams per connection only.
// - unsent response bytes: a response handed to gRPC stays in memory until
//   the client's flow-control window lets it out; a client that never opens
//   its window would make the server hold every response it asks for. The
//   responses not yet written are counted per connection (the peer address)
//   and per server, each as its serialized bytes plus the in-memory size of
//   the message it came from (SpaceUsedLong; the call keeps both until it
//   ends; every service but gRPC's own "/grpc." ones must send generated
//   protobuf messages, as the servers' services do); a response that would pass either bound is
//   not sent and its call ends RESOURCE_EXHAUSTED; until that connection
//   has read what it holds, its new calls are refused before their handlers
//   run (a client that does not read gets no more work done). A bidirectional stream
//   (Session) has at most one write in flight, so only unary and
//   server-streaming responses are counted (a Session stream's messages pay
//   nothing but the call count).
#pragma once

#include <cstdint>
#include <memory>

#include <grpcpp/support/server_interceptor.h>

#include "rpc/server_limits.h"

namespace aeropilot::rpc {

class CallAdmission {
 public:
  explicit CallAdmission(const ServerLimits& limits);
  ~CallAdmission();
  CallAdmission(const CallAdmission&) = delete;
  CallAdmission& operator=(const CallAdmission&) = delete;

  // For ServerBuilder::experimental().SetInterceptorCreators (the factory
  // shares this object's counters and may outlive it).
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeInterceptorFactory();

  struct Counts {
    uint64_t live_calls = 0;
    uint64_t live_health_watches = 0;
    uint64_t unsent_bytes = 0;
    uint64_t refused_calls = 0;      // past max_calls / max_health_watches
    uint64_t refused_responses = 0;  // past an unsent-bytes bound
  };
  Counts counts() const;

  class State;  // shared with the interceptors (rpc/call_admission.cc)

 private:
  std::shared_ptr<State> state_;
};

}  // namespace aeropilot::rpc
