aeropilot_bench(trainer_update_bench SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/trainer_update_bench.cc LIBS aeropilot_ddpg)
