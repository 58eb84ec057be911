// libFuzzer target over checkpoint decoding as the eval server runs it:
// Policy::FromBytes with the default CheckpointLimits on arbitrary bytes.
// Beyond the sanitizers, fuzz.sh runs it with -malloc_limit_mb (one
// allocation larger than that from a 64 KiB input is a bomb that got through)
// and a low -rss_limit_mb. Checks: a refusal is INVALID_ARGUMENT or
// RESOURCE_EXHAUSTED with a short message starting "checkpoint: "; a decoded
// policy is within the limits, acts on an observation and survives its own
// round trip.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz/fuzz_check.h"
#include "nn/policy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace aeropilot::nn;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const CheckpointLimits limits;
  const absl::StatusOr<Policy> policy = Policy::FromBytes(bytes, limits);
  if (!policy.ok()) {
    const absl::Status& s = policy.status();
    AEROPILOT_FUZZ_CHECK(s.code() == absl::StatusCode::kInvalidArgument ||
                             s.code() == absl::StatusCode::kResourceExhausted,
                         "code %d: %s", static_cast<int>(s.code()), std::string(s.message()).c_str());
    AEROPILOT_FUZZ_CHECK(s.message().substr(0, 12) == "checkpoint: ", "%s",
                         std::string(s.message()).c_str());
    // Messages quote at most a short piece of the input (nn/brief_text.h).
    AEROPILOT_FUZZ_CHECK(s.message().size() < 600, "%zu characters", s.message().size());
    return 0;
  }
  for (int n : policy->actor().sizes())
    AEROPILOT_FUZZ_CHECK(n >= 1 && n <= limits.max_layer_width, "layer of %d", n);
  AEROPILOT_FUZZ_CHECK(policy->actor().params().Size() <= limits.max_parameters, "%lld parameters",
                       static_cast<long long>(policy->actor().params().Size()));
  AEROPILOT_FUZZ_CHECK(policy->decision_interval() >= 1, "interval %d", policy->decision_interval());
  std::vector<double> observation(policy->observation_size(), 0.5);
  const std::vector<double> action = policy->Act(observation);
  AEROPILOT_FUZZ_CHECK(static_cast<int>(action.size()) == policy->action_size(), "%zu actions",
                       action.size());
  const absl::StatusOr<Policy> again = Policy::FromBytes(policy->ToBytes(), limits);
  AEROPILOT_FUZZ_CHECK(again.ok(), "round trip: %s", std::string(again.status().message()).c_str());
  AEROPILOT_FUZZ_CHECK(again->actor().sizes() == policy->actor().sizes(), "round trip sizes");
  return 0;
}
