# The environment service: episode registry, sessions, limits, fair scheduler,
# the gRPC edge (aeropilot_env) and aeropilot-env-server. The option/proto
# conversion is aeropilot_protocol's.
add_library(aeropilot_env
  slice_queue.cc
  fair_scheduler.cc
  session_expiry.cc
  episode_registry.cc
  grpc_status.cc
  batch_errors.cc
  step_batch.cc
  reset_batch.cc
  batch_results.cc
  env_core.cc
  env_service.cc
  env_metrics.cc
  env_server.cc)
target_include_directories(aeropilot_env PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(aeropilot_env PRIVATE AEROPILOT_VERSION="${PROJECT_VERSION}")
target_link_libraries(aeropilot_env PUBLIC
  aeropilot_sim aeropilot_protocol aeropilot_proto gRPC::grpc++ gRPC::grpc++_reflection spdlog::spdlog
  absl::status absl::statusor absl::synchronization Threads::Threads)

# TLS / mTLS / bearer-token credentials (rpc).
target_link_libraries(aeropilot_env PUBLIC aeropilot_rpc)

# Prometheus metrics (--metrics-address).
target_link_libraries(aeropilot_env PUBLIC aeropilot_metrics)

add_executable(aeropilot-env-server main.cc)
target_link_libraries(aeropilot-env-server PRIVATE aeropilot_env CLI11::CLI11)
install(TARGETS aeropilot-env-server RUNTIME DESTINATION bin)
