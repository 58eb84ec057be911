aeropilot_test(eval_core_test
  SOURCES pole_placement_test.cc gain_table_test.cc response_metrics_test.cc
          oscillation_test.cc margins_test.cc batch_test.cc
  LIBS aeropilot_eval_core)
aeropilot_test(eval_service_test
  SOURCES eval_service_test.cc
  LIBS aeropilot_eval_service)
