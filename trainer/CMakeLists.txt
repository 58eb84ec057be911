# aeropilot_nn: networks, Adam, checkpoint format and Policy; no gRPC (the eval
# server links it to run checkpoints in-process).
add_library(aeropilot_nn
  nn/mlp.cc
  nn/adam.cc
  nn/tensor_archive.cc
  nn/action_map.cc
  nn/observation_normaliser.cc
  nn/policy.cc)
target_include_directories(aeropilot_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_nn PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

# aeropilot_ddpg: agent, replay buffer, OU noise, configuration; no gRPC.
add_library(aeropilot_ddpg
  ddpg/ou_noise.cc
  ddpg/replay_buffer.cc
  ddpg/agent.cc
  ddpg/config.cc)
target_link_libraries(aeropilot_ddpg PUBLIC aeropilot_nn yaml-cpp)

# aeropilot_trainer: the remote env client and the training loop.
add_library(aeropilot_trainer
  env_session.cc
  state_features.cc
  config_flags.cc
  trainer.cc)
target_link_libraries(aeropilot_trainer PUBLIC aeropilot_ddpg aeropilot_proto aeropilot_server_common
                      spdlog::spdlog CLI11::CLI11)

add_executable(aeropilot-train main.cc)
target_link_libraries(aeropilot-train PRIVATE aeropilot_trainer)

add_executable(aeropilot-policy-eval policy_eval_main.cc)
target_link_libraries(aeropilot-policy-eval PRIVATE aeropilot_trainer)
