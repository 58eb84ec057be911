aeropilot_test(access_control_test
  SOURCES access_control_test.cc test_certificates.cc
  LIBS aeropilot_rpc aeropilot_health_proto aeropilot_proto)
aeropilot_test(security_options_test
  SOURCES security_options_test.cc
  LIBS aeropilot_rpc)
aeropilot_test(transport_limits_test
  SOURCES transport_limits_test.cc
  LIBS aeropilot_rpc)
if(TARGET aeropilot_env)
  aeropilot_test(env_server_access_test
    SOURCES env_server_access_test.cc test_certificates.cc
    LIBS aeropilot_env aeropilot_rpc aeropilot_health_proto)
endif()
if(TARGET aeropilot_env AND TARGET aeropilot_trainer)
  aeropilot_test(trainer_access_test
    SOURCES trainer_access_test.cc test_certificates.cc
    LIBS aeropilot_trainer aeropilot_env aeropilot_rpc)
endif()
