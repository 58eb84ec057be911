# aeropilot_ddpg: agent, replay buffer, OU noise, configuration; no gRPC.
add_library(aeropilot_ddpg
  ddpg/ou_noise.cc
  ddpg/exploration_noise.cc
  ddpg/replay_buffer.cc
  ddpg/replay_priorities.cc
  ddpg/sum_tree.cc
  ddpg/learning_rate_schedule.cc
  ddpg/agent.cc
  ddpg/config.cc)
target_link_libraries(aeropilot_ddpg PUBLIC aeropilot_nn yaml-cpp absl::status absl::statusor)

# aeropilot_trainer: the env connections and the training loop, one concept a file:
# env_session (one stream), env_fleet (all streams, slots, reconnects),
# run_setup (the server's contract), gain_table (the actor's pre-training table), episode_tracker (results -> transitions),
# run_log (CSV, progress, summary), run_state (state.apck), trainer (the loop).
add_library(aeropilot_trainer
  env_session.cc
  env_fleet.cc
  run_setup.cc
  gain_table.cc
  episode_tracker.cc
  run_log.cc
  run_state.cc
  state_features.cc
  config_flags.cc
  trainer.cc)
target_link_libraries(aeropilot_trainer PUBLIC aeropilot_ddpg aeropilot_proto aeropilot_rpc
                      spdlog::spdlog CLI11::CLI11)

add_executable(aeropilot-train main.cc)
target_link_libraries(aeropilot-train PRIVATE aeropilot_trainer)
