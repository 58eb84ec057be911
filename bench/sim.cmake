aeropilot_bench(sim_step_bench SOURCES ${CMAKE_CURRENT_LIST_DIR}/sim_step_bench.cc LIBS aeropilot_sim)
