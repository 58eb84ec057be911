# Server plumbing shared by aeropilot-env-server, aeropilot-eval-server and the
# gRPC clients (trainer, tools): TLS / mTLS credentials, bearer-token checks on
# the server and token metadata on the client, the CLI flags for both, and
# INVALID_ARGUMENT for request bytes that do not parse, the shutdown flags.
# No physics here.
add_library(aeropilot_server_common
  read_text_file.cc
  bearer_token.cc
  bearer_token_processor.cc
  bearer_token_interceptor.cc
  server_security.cc
  client_security.cc
  security_flags.cc
  parse_status_interceptor.cc
  shutdown_flags.cc)
target_include_directories(aeropilot_server_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_server_common PUBLIC gRPC::grpc++ CLI11::CLI11)
