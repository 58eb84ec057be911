#include "server/eval/gain_policy.h"

#include <cstdio>

namespace aeropilot::eval {

std::string ConstantGainPolicy::Label() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "gains:%g,%g,%g,%g", gains_.k_dc, gains_.k_a, gains_.k_i,
                gains_.k_g);
  return buf;
}

std::shared_ptr<const GainPolicy> LoadBaselinePolicy(const std::string& csv_path) {
  return std::make_shared<GainTablePolicy>(TableFromRows(ReadGainTableCsv(csv_path)), "baseline");
}

}  // namespace aeropilot::eval
