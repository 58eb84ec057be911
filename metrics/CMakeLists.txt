# aeropilot_metrics: Prometheus metrics of the servers (Debian's prometheus-cpp):
# the /metrics HTTP endpoint, the gRPC server interceptor that counts and times
# every call by method and status, rejections and limit hits, and values read
# at scrape time (a server's own counters). No physics, no service code.
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(aeropilot_metrics
  limit_name.cc
  rpc_metrics.cc
  rpc_metrics_interceptor.cc
  rejections.cc
  scraped_values.cc
  metrics_endpoint.cc
  metrics_flags.cc)
target_include_directories(aeropilot_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_metrics PUBLIC
  prometheus-cpp::core prometheus-cpp::pull gRPC::grpc++ CLI11::CLI11
  absl::status absl::statusor absl::synchronization absl::flat_hash_map)
