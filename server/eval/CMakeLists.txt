# Evaluation: the policy-scoring core (no gRPC; linked by the service, the
# baseline-table tool, the tests and the benchmarks) and the EvalService.
add_library(aeropilot_eval_core
  linear_model.cc
  pole_placement.cc
  gain_table.cc
  baseline_design.cc
  gain_policy.cc
  oscillation.cc
  response_metrics.cc
  episode_runner.cc
  margins.cc
  batch.cc)
target_include_directories(aeropilot_eval_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_eval_core PUBLIC aeropilot_sim Eigen3::Eigen Threads::Threads)
target_compile_definitions(aeropilot_eval_core PRIVATE
  AEROPILOT_BASELINE_TABLE="${CMAKE_CURRENT_SOURCE_DIR}/data/baseline_gains.csv")

# The generator of data/baseline_gains.csv (source in tools/baseline).
add_executable(aeropilot-baseline-table ${PROJECT_SOURCE_DIR}/tools/baseline/main.cc)
target_link_libraries(aeropilot-baseline-table PRIVATE aeropilot_eval_core CLI11::CLI11)

# Checkpoints (trainer/nn) and the protocol conversions.
add_library(aeropilot_eval_policy checkpoint_policy.cc)
target_link_libraries(aeropilot_eval_policy PUBLIC aeropilot_eval_core aeropilot_nn)

add_library(aeropilot_eval_service request_convert.cc eval_service.cc)
target_link_libraries(aeropilot_eval_service PUBLIC
  aeropilot_eval_policy aeropilot_proto gRPC::grpc++)

add_executable(aeropilot-eval-server main.cc)
target_link_libraries(aeropilot-eval-server PRIVATE
  aeropilot_eval_service aeropilot_server_common CLI11::CLI11 spdlog::spdlog)
install(TARGETS aeropilot-eval-server RUNTIME DESTINATION bin)
