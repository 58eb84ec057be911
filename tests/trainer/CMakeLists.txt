aeropilot_test(trainer_exploration_noise_test SOURCES exploration_noise_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_replay_buffer_test SOURCES replay_buffer_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_agent_test SOURCES agent_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_sum_tree_test SOURCES sum_tree_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_replay_priorities_test SOURCES replay_priorities_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_critic_loss_test SOURCES critic_loss_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_learning_rate_schedule_test SOURCES learning_rate_schedule_test.cc LIBS aeropilot_ddpg)
aeropilot_test(trainer_gain_table_test SOURCES gain_table_test.cc LIBS aeropilot_trainer)
aeropilot_test(trainer_config_test SOURCES config_test.cc LIBS aeropilot_trainer)
aeropilot_test(trainer_episode_tracker_test SOURCES episode_tracker_test.cc LIBS aeropilot_trainer)
aeropilot_test(trainer_run_log_test SOURCES run_log_test.cc LIBS aeropilot_trainer)
aeropilot_test(trainer_env_fleet_test SOURCES env_fleet_test.cc LIBS aeropilot_trainer aeropilot_env)
aeropilot_test(trainer_integration_test SOURCES train_integration_test.cc LIBS aeropilot_trainer)
if(TARGET aeropilot-env-server)
  add_dependencies(trainer_integration_test aeropilot-env-server)
endif()
aeropilot_test(trainer_env_session_spread_test SOURCES env_session_spread_test.cc LIBS aeropilot_trainer aeropilot_env)
aeropilot_test(trainer_kill_resume_test SOURCES kill_resume_test.cc LIBS aeropilot_trainer)
if(TARGET aeropilot-env-server)
  add_dependencies(trainer_kill_resume_test aeropilot-env-server aeropilot-train)
endif()
# The command line of the real binary: exit codes and messages.
add_test(NAME trainer_cli_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/train_cli_test.py
                 ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(trainer_cli_test PROPERTIES LABELS trainer TIMEOUT 300)
# Same seed, same policy bytes on any host of the build's numeric level; only
# meaningful at the level the digest was made at (sanitizer and fuzz trees
# build at the compiler's default level and skip it).
if(AEROPILOT_MARCH STREQUAL "x86-64-v3")
  add_test(NAME trainer_reproducible_run_test
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reproducible_run_test.py
                   ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(trainer_reproducible_run_test PROPERTIES LABELS trainer TIMEOUT 300)
endif()
