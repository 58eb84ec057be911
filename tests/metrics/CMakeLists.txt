# The servers' Prometheus metrics from outside: the env and eval binaries'
# /metrics read strictly after real gRPC traffic, and a real Prometheus
# scraping an env server (skipped, saying so, without the prometheus binary).
add_library(aeropilot_metrics_test_util STATIC exposition.cc http_get.cc)
target_include_directories(aeropilot_metrics_test_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_metrics_test_util PUBLIC absl::statusor absl::strings)

aeropilot_test(metrics_server_test SOURCES server_metrics_test.cc
  LIBS aeropilot_metrics_test_util aeropilot_env aeropilot_proto)
add_dependencies(metrics_server_test aeropilot-env-server aeropilot-eval-server)

aeropilot_test(metrics_prometheus_test SOURCES prometheus_test.cc
  LIBS aeropilot_metrics_test_util aeropilot_env aeropilot_proto nlohmann_json::nlohmann_json)
add_dependencies(metrics_prometheus_test aeropilot-env-server)

aeropilot_test(metrics_unit_test SOURCES limit_name_test.cc LIBS aeropilot_metrics)
