# The dm_env_rpc transport of the env server (aeropilot_dm_env_rpc), built when
# proto/dm_env_rpc could generate the protocol; aeropilot-env-server then
# serves dm_env_rpc.v1.Environment beside EnvService.
if(NOT TARGET aeropilot_dm_env_rpc_proto)
  return()
endif()

add_library(aeropilot_dm_env_rpc
  tensors.cc
  world_settings.cc
  specs.cc
  environment_stream.cc
  environment_service.cc)
target_include_directories(aeropilot_dm_env_rpc PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_dm_env_rpc PUBLIC
  aeropilot_env aeropilot_protocol aeropilot_dm_env_rpc_proto
  absl::status absl::statusor absl::strings spdlog::spdlog)

target_link_libraries(aeropilot-env-server PRIVATE aeropilot_dm_env_rpc)
target_compile_definitions(aeropilot-env-server PRIVATE AEROPILOT_WITH_DM_ENV_RPC)
