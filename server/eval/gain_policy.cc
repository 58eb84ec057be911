#include "server/eval/gain_policy.h"

#include <cstdio>

namespace aeropilot::eval {

std::string ConstantGainPolicy::Label() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "gains:%g,%g,%g,%g", gains_.k_dc, gains_.k_a, gains_.k_i,
                gains_.k_g);
  return buf;
}

absl::StatusOr<std::shared_ptr<const GainPolicy>> LoadBaselinePolicy(const std::string& csv_path) {
  absl::StatusOr<std::vector<GainTableRow>> rows = ReadGainTableCsv(csv_path);
  if (!rows.ok()) return rows.status();
  absl::StatusOr<GainTable> table = TableFromRows(*rows);
  if (!table.ok()) return table.status();
  return std::make_shared<GainTablePolicy>(*std::move(table), "baseline");
}

}  // namespace aeropilot::eval
