add_library(aeropilot_gainfit nelder_mead.cc differential_evolution.cc per_episode_search.cc)
target_include_directories(aeropilot_gainfit PUBLIC ${PROJECT_SOURCE_DIR})
# The per-episode search judges stability by the evaluator's own episode verdict
# (eval core: no gRPC).
target_link_libraries(aeropilot_gainfit PUBLIC aeropilot_eval_core aeropilot_sim)
add_executable(aeropilot-gain-fit gain_fit_main.cc)
target_link_libraries(aeropilot-gain-fit PRIVATE aeropilot_gainfit aeropilot_sim CLI11::CLI11
  nlohmann_json::nlohmann_json Threads::Threads)
