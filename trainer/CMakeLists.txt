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
target_link_libraries(aeropilot_trainer PUBLIC aeropilot_ddpg aeropilot_proto aeropilot_rpc
                      spdlog::spdlog CLI11::CLI11)

add_executable(aeropilot-train main.cc)
target_link_libraries(aeropilot-train PRIVATE aeropilot_trainer)
