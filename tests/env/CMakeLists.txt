# Env service tests: in-process servers on free loopback ports, plus the
# aeropilot-env-server binary itself.
aeropilot_test(env_unit_test SOURCES env_unit_test.cc LIBS aeropilot_env)
aeropilot_test(env_service_test SOURCES env_service_test.cc LIBS aeropilot_env)
aeropilot_test(env_session_test SOURCES env_session_test.cc LIBS aeropilot_env)
aeropilot_test(env_bad_input_test SOURCES env_bad_input_test.cc LIBS aeropilot_env)
aeropilot_test(env_divergence_test SOURCES env_divergence_test.cc LIBS aeropilot_env)
aeropilot_test(env_server_test SOURCES env_server_test.cc
  LIBS aeropilot_env aeropilot_health_proto)
add_dependencies(env_server_test aeropilot-env-server)
aeropilot_test(env_columns_test SOURCES env_columns_test.cc LIBS aeropilot_env)
aeropilot_test(fair_scheduler_test SOURCES fair_scheduler_test.cc LIBS aeropilot_env)
