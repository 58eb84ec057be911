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
