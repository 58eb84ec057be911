# aeropilot-load-env: the env-server load test driver (docs/hardening.md).
# Needs the aeropilot_env target only for the server binary it starts.
if(TARGET aeropilot_proto)
  aeropilot_bench(aeropilot-load-env
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/load_env_main.cc
            ${CMAKE_CURRENT_LIST_DIR}/load_client.cc
            ${CMAKE_CURRENT_LIST_DIR}/load_server_process.cc
    LIBS aeropilot_proto aeropilot_rpc gRPC::grpc++ CLI11::CLI11
         nlohmann_json::nlohmann_json absl::status absl::statusor)
  target_include_directories(aeropilot-load-env PRIVATE ${PROJECT_SOURCE_DIR})
  if(TARGET aeropilot-env-server)
    add_dependencies(aeropilot-load-env aeropilot-env-server)
  endif()
endif()
