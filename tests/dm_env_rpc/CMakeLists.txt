# The dm_env_rpc transport's mapping without gRPC (tensor rules, settings,
# the stream's states over an in-process env core); only when it is built.
if(TARGET aeropilot_dm_env_rpc)
  aeropilot_test(dm_env_rpc_unit_test SOURCES dm_env_rpc_unit_test.cc LIBS aeropilot_dm_env_rpc)
endif()
