# aeropilot_nn: the networks, Adam, the checkpoint format and Policy (the actor
# forward pass a checkpoint flies). Neutral: Eigen, JSON and absl::Status only, no gRPC, no
# trainer, no sim; the trainer writes checkpoints with it, the eval server and
# the tools read them.
add_library(aeropilot_nn
  mlp.cc
  adam.cc
  file_bytes.cc
  tensor_archive.cc
  action_map.cc
  observation_normaliser.cc
  policy.cc)
target_include_directories(aeropilot_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_nn PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      absl::status absl::statusor)

