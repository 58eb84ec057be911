aeropilot_test(eval_core_test
  SOURCES pole_placement_test.cc gain_table_test.cc response_metrics_test.cc
          oscillation_test.cc margins_test.cc batch_test.cc
  LIBS aeropilot_eval_core)
aeropilot_test(eval_service_test
  SOURCES eval_service_test.cc decision_interval_test.cc
  LIBS aeropilot_eval_service)
aeropilot_test(eval_server_test
  SOURCES eval_server_test.cc
  LIBS aeropilot_health_proto aeropilot_proto)
target_include_directories(eval_server_test PRIVATE ${PROJECT_SOURCE_DIR})  # tests/env/server_process.h
add_dependencies(eval_server_test aeropilot-eval-server)
aeropilot_test(eval_checkpoint_directory_test
  SOURCES checkpoint_directory_test.cc
  LIBS aeropilot_eval_service)
aeropilot_test(eval_request_limits_test
  SOURCES request_limits_test.cc
  LIBS aeropilot_eval_service)
