add_library(aeropilot_gainfit nelder_mead.cc differential_evolution.cc)
target_include_directories(aeropilot_gainfit PUBLIC ${PROJECT_SOURCE_DIR})
add_executable(aeropilot-gain-fit gain_fit_main.cc)
target_link_libraries(aeropilot-gain-fit PRIVATE aeropilot_gainfit aeropilot_sim CLI11::CLI11
  nlohmann_json::nlohmann_json Threads::Threads)
