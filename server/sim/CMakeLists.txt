# The physics core: no gRPC here, so the env server, the eval server and the
# tests all link the same model.
add_library(aeropilot_sim
  atmosphere.cc
  aero.cc
  airframe.cc
  closed_loop.cc
  reference_filter.cc
  options.cc
  action_space.cc
  observation.cc
  episode.cc)
target_include_directories(aeropilot_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aeropilot_sim PUBLIC Eigen3::Eigen absl::status)
