# The one protocol <-> sim conversion (server/protocol), and the env and eval
# services seen through it.
aeropilot_test(protocol_episode_options_test SOURCES episode_options_test.cc
  LIBS aeropilot_protocol)
aeropilot_test(protocol_echo_test SOURCES echo_test.cc
  LIBS aeropilot_protocol aeropilot_env aeropilot_eval_service)
aeropilot_test(protocol_result_columns_test SOURCES result_columns_test.cc
  LIBS aeropilot_protocol aeropilot_env)
