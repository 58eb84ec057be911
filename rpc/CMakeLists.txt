# aeropilot_rpc: the gRPC plumbing shared by the servers (env, eval) and the
# clients (trainer, probes, benchmarks): TLS / mTLS credentials, bearer-token
# checks on the server and token metadata on the client, the CLI flags for
# both, INVALID_ARGUMENT for request bytes that do not parse, the shutdown
# flags. No physics, no trainer.
add_library(aeropilot_rpc
  read_text_file.cc
  bearer_token.cc
  bearer_token_processor.cc
  bearer_token_interceptor.cc
  server_security.cc
  client_security.cc
  security_flags.cc
  parse_status_interceptor.cc
  shutdown_flags.cc
  server_limits.cc
  call_admission.cc
  listener.cc)
target_include_directories(aeropilot_rpc PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_rpc PUBLIC gRPC::grpc++ CLI11::CLI11 absl::status absl::statusor
  absl::str_format absl::synchronization protobuf::libprotobuf PRIVATE spdlog::spdlog)
