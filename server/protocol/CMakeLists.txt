# The one conversion between the protocol (aeropilot.v1 messages) and the sim:
# episode options <-> sim requests, resolved options, states and results (one
# message per episode, or the packed arrays of the columnar batches), and the
# sim's part of GetSpec. Used by the env and the eval services.
add_library(aeropilot_protocol
  field_status.cc
  episode_options.cc
  episode_result.cc
  packed_array.cc
  result_columns.cc
  spec.cc)
target_include_directories(aeropilot_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_protocol PUBLIC
  aeropilot_sim aeropilot_proto absl::status absl::statusor)
