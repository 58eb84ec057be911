# Small gRPC clients for deployments: a grpc.health.v1 probe (the image's
# HEALTHCHECK), a per-replica EnvService.Stats reader and a one-call
# EvalService check (deploy/test.sh). All take the client security flags of
# aeropilot-train (rpc: TLS, mTLS, bearer token).
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(health_proto ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)
set(health_base ${gen_dir}/grpc/health/v1/health)
file(MAKE_DIRECTORY ${gen_dir})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)
add_custom_command(
  OUTPUT ${health_base}.pb.cc ${health_base}.pb.h ${health_base}.grpc.pb.cc ${health_base}.grpc.pb.h
  COMMAND protobuf::protoc
  ARGS --grpc_out=${gen_dir} --cpp_out=${gen_dir}
       -I ${CMAKE_CURRENT_SOURCE_DIR}
       --plugin=protoc-gen-grpc=${grpc_cpp_plugin}
       ${health_proto}
  DEPENDS ${health_proto}
  COMMENT "protoc health.proto")

add_library(aeropilot_health_proto ${health_base}.pb.cc ${health_base}.grpc.pb.cc)
target_include_directories(aeropilot_health_proto PUBLIC ${gen_dir})
target_link_libraries(aeropilot_health_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
target_compile_options(aeropilot_health_proto PRIVATE -w)

add_library(aeropilot_deploy_probes health_check.cc resolve_addresses.cc)
target_include_directories(aeropilot_deploy_probes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_deploy_probes PUBLIC aeropilot_health_proto aeropilot_rpc
                      gRPC::grpc++ absl::status absl::statusor)

add_executable(aeropilot-health-probe health_probe_main.cc)
target_link_libraries(aeropilot-health-probe PRIVATE aeropilot_deploy_probes CLI11::CLI11)

add_executable(aeropilot-env-stats env_stats_main.cc)
target_link_libraries(aeropilot-env-stats PRIVATE aeropilot_deploy_probes aeropilot_proto
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(aeropilot-evaluate evaluate_main.cc)
target_link_libraries(aeropilot-evaluate PRIVATE aeropilot_deploy_probes aeropilot_proto CLI11::CLI11
                      nlohmann_json::nlohmann_json)
