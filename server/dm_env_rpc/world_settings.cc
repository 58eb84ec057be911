#include "server/dm_env_rpc/world_settings.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <limits>
#include <vector>

#include <absl/status/status.h>
#include <absl/strings/str_cat.h>
#include <absl/strings/string_view.h>
#include <absl/strings/str_join.h>

#include "server/dm_env_rpc/tensors.h"
#include "server/protocol/episode_options.h"
#include "server/protocol/field_status.h"
#include "server/sim/options.h"

namespace aeropilot::dm_env_rpc {
namespace {

using google::protobuf::EnumDescriptor;
using google::protobuf::FieldDescriptor;

absl::Status Invalid(const std::string& field, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", why));
}

std::string KnownSettings() {
  std::vector<std::string> names;
  for (const sim::OptionDef& d : sim::EpisodeOptionDefs()) names.emplace_back(d.name);
  return absl::StrJoin(names, ", ");
}

// The name a setting gives an enum value: its proto name without the prefix
// the enum's zero value shares ("REWARD_VARIANT_UNSPECIFIED"), lower case.
std::string SettingName(const EnumDescriptor& type, int index) {
  const std::string& zero = type.FindValueByNumber(0)->name();
  std::string name = type.value(index)->name().substr(zero.rfind('_') + 1);
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return name;
}

absl::StatusOr<int> EnumNumber(const EnumDescriptor& type, const proto::Tensor& value,
                               const std::string& field) {
  if (value.payload_case() != proto::Tensor::kStrings) {
    const absl::StatusOr<uint64_t> number = UnsignedScalar(value, field);
    if (!number.ok()) return number.status();
    // Range and meaning are checked with the options (ToEpisodeRequest).
    return static_cast<int>(std::min<uint64_t>(*number, std::numeric_limits<int>::max()));
  }
  const absl::StatusOr<std::string> text = StringScalar(value, field);
  if (!text.ok()) return text.status();
  std::vector<std::string> names;
  for (int i = 0; i < type.value_count(); ++i) {
    if (type.value(i)->number() == 0) continue;
    names.push_back(SettingName(type, i));
    if (names.back() == *text) return type.value(i)->number();
  }
  return Invalid(field, absl::StrCat("'", *text, "' is not one of ", absl::StrJoin(names, ", "),
                                     " (", type.name(), ")"));
}

absl::Status ApplySetting(const std::string& name, const proto::Tensor& value,
                          v1::EpisodeOptions* options) {
  const std::string field = "settings." + name;
  const sim::OptionDef* def = sim::FindOptionDef(name);
  if (def == nullptr) {
    return Invalid(field, absl::StrCat("unknown setting (the settings are the episode options ",
                                       KnownSettings(), ")"));
  }
  const FieldDescriptor* f = v1::EpisodeOptions::descriptor()->FindFieldByName(name);
  if (f == nullptr) {
    return absl::InternalError(absl::StrCat("option ", name, " has no EpisodeOptions field"));
  }
  const google::protobuf::Reflection& r = *options->GetReflection();
  if (f->is_repeated() && f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
    const absl::StatusOr<std::vector<double>> values = RealElements(value, field);
    if (!values.ok()) return values.status();
    r.ClearField(options, f);
    for (double v : *values) r.AddDouble(options, f, v);
    return absl::OkStatus();
  }
  switch (f->is_repeated() ? FieldDescriptor::MAX_CPPTYPE : f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE: {
      const absl::StatusOr<std::vector<double>> values = RealElements(value, field);
      if (!values.ok()) return values.status();
      if (values->size() != 1) {
        return Invalid(field, absl::StrCat("expected one value, got ", values->size()));
      }
      r.SetDouble(options, f, values->front());
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_UINT64:
    case FieldDescriptor::CPPTYPE_UINT32: {
      const absl::StatusOr<uint64_t> v = UnsignedScalar(value, field);
      if (!v.ok()) return v.status();
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_UINT64) {
        r.SetUInt64(options, f, *v);
      } else if (*v > std::numeric_limits<uint32_t>::max()) {
        return Invalid(field, absl::StrCat(*v, " is outside [", def->min, ", ", def->max, "]"));
      } else {
        r.SetUInt32(options, f, static_cast<uint32_t>(*v));
      }
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_ENUM: {
      const absl::StatusOr<int> number = EnumNumber(*f->enum_type(), value, field);
      if (!number.ok()) return number.status();
      r.SetEnumValue(options, f, *number);
      return absl::OkStatus();
    }
    default:
      return absl::InternalError(absl::StrCat("option ", name, ": field type not handled"));
  }
}

}  // namespace

absl::StatusOr<v1::EpisodeOptions> MergeSettings(const v1::EpisodeOptions& base,
                                                 const Settings& settings) {
  v1::EpisodeOptions options = base;
  // In name order, so the first bad setting reported does not depend on the
  // map's order.
  std::vector<const Settings::value_type*> sorted;
  for (const auto& entry : settings) sorted.push_back(&entry);
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->first < b->first; });
  for (const auto* entry : sorted) {
    if (absl::Status s = ApplySetting(entry->first, entry->second, &options); !s.ok()) return s;
  }
  // Checked by the one conversion EnvService's Reset uses.
  const absl::StatusOr<sim::EpisodeRequest> request = protocol::ToEpisodeRequest(options);
  if (!request.ok()) return protocol::PrefixField("settings", request.status());
  return options;
}

sim::ActionMode ActionModeOf(const v1::EpisodeOptions& options) {
  const absl::StatusOr<sim::EpisodeRequest> request = protocol::ToEpisodeRequest(options);
  return sim::ResolveEpisodeConfig(request.ok() ? *request : sim::EpisodeRequest{}, 0)
      .action_mode;
}

}  // namespace aeropilot::dm_env_rpc
