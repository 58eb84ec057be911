#include "server/eval/request_limits.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "aeropilot/v1/eval.pb.h"

namespace aeropilot::eval {
namespace {

// Sets every scalar field of `m` to a value that encodes at its largest.
void FillLargest(google::protobuf::Message* m) {
  using google::protobuf::FieldDescriptor;
  const google::protobuf::Reflection* r = m->GetReflection();
  const google::protobuf::Descriptor* d = m->GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE: r->SetDouble(m, f, 1.5); break;
      case FieldDescriptor::CPPTYPE_FLOAT: r->SetFloat(m, f, 1.5f); break;
      case FieldDescriptor::CPPTYPE_UINT32: r->SetUInt32(m, f, UINT32_MAX); break;
      case FieldDescriptor::CPPTYPE_INT32: r->SetInt32(m, f, -1); break;
      case FieldDescriptor::CPPTYPE_UINT64: r->SetUInt64(m, f, UINT64_MAX); break;
      case FieldDescriptor::CPPTYPE_INT64: r->SetInt64(m, f, -1); break;
      case FieldDescriptor::CPPTYPE_BOOL: r->SetBool(m, f, true); break;
      default: break;  // State and GainVector hold only numbers
    }
  }
}

uint64_t MeasureBytesPerStep() {
  v1::Trajectory one;
  FillLargest(one.add_states());
  FillLargest(one.add_gains());
  return one.ByteSizeLong();
}

}  // namespace

uint64_t TrajectoryBytesPerStep() {
  static const uint64_t bytes = MeasureBytesPerStep();
  return bytes;
}

absl::Status CheckRequestWork(const std::vector<sim::EpisodeConfig>& configs,
                              bool with_trajectories, const RequestLimits& limits,
                              const std::string& count_field,
                              const std::function<std::string(size_t)>& item_name) {
  uint64_t total = 0, steps = 0;
  for (size_t i = 0; i < configs.size(); ++i) {
    // Both factors are bounded by the option table (100,000 and 1,000).
    const uint64_t n = static_cast<uint64_t>(configs[i].max_steps);
    const uint64_t work = n * static_cast<uint64_t>(configs[i].substeps);
    if (work > limits.max_episode_substeps) {
      return absl::ResourceExhaustedError(
          item_name(i) + ": max_steps " + std::to_string(n) + " x substeps " +
          std::to_string(configs[i].substeps) + " = " + std::to_string(work) +
          " substeps exceed this server's limit of " + std::to_string(limits.max_episode_substeps) +
          " per episode (max_episode_substeps, --max-episode-substeps)");
    }
    total += work;
    steps += n + 1;
  }
  if (total > limits.max_request_substeps) {
    return absl::ResourceExhaustedError(
        count_field + ": " + std::to_string(configs.size()) + " episodes need " +
        std::to_string(total) + " substeps (max_steps x substeps), over this server's limit of " +
        std::to_string(limits.max_request_substeps) +
        " per request (max_request_substeps, --max-request-substeps)");
  }
  if (with_trajectories) {
    const uint64_t bytes = steps * TrajectoryBytesPerStep();
    if (bytes > limits.max_trajectory_bytes) {
      return absl::ResourceExhaustedError(
          "include_trajectories: " + std::to_string(configs.size()) + " episodes of " +
          std::to_string(steps) + " recorded states in all make up to " + std::to_string(bytes) +
          " bytes of trajectories, over this server's limit of " +
          std::to_string(limits.max_trajectory_bytes) +
          " (max_trajectory_bytes, --max-trajectory-mb)");
    }
  }
  return absl::OkStatus();
}

}  // namespace aeropilot::eval
