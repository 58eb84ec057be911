#include "tests/metrics/exposition.h"

#include <cmath>
#include <cstdlib>
#include <set>

#include "absl/strings/str_cat.h"

namespace aeropilot::testing {
namespace {

bool IsNameStart(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':'; }
bool IsNameChar(char c) { return IsNameStart(c) || (c >= '0' && c <= '9'); }

bool ValidName(const std::string& s, bool label) {
  if (s.empty() || !IsNameStart(s[0]) || (label && s[0] == ':')) return false;
  for (char c : s) {
    if (!IsNameChar(c) || (label && c == ':')) return false;
  }
  return true;
}

// Go's ParseFloat as Prometheus uses it: decimal or exponent form, [+-]Inf, NaN.
bool ParseValue(const std::string& s, double* out) {
  if (s == "+Inf" || s == "Inf") { *out = INFINITY; return true; }
  if (s == "-Inf") { *out = -INFINITY; return true; }
  if (s == "NaN" || s == "Nan" || s == "nan") { *out = NAN; return true; }
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*out);
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() > suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

absl::StatusOr<Exposition> Exposition::Parse(const std::string& text) {
  Exposition e;
  std::map<std::string, std::string> types;  // declared families
  std::set<std::string> seen_series;
  int line_no = 0;
  size_t pos = 0;
  if (!text.empty() && text.back() != '\n') return absl::InvalidArgumentError("no final newline");
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    const auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrCat("line ", line_no, " '", line, "': ", why));
    };
    if (line.empty()) continue;
    if (line[0] == '#') {
      // "# HELP name text" / "# TYPE name type"; other comments are allowed.
      if (line.rfind("# HELP ", 0) == 0 || line.rfind("# TYPE ", 0) == 0) {
        const std::string rest = line.substr(7);
        const size_t sp = rest.find(' ');
        const std::string name = rest.substr(0, sp);
        if (!ValidName(name, false)) return bad("bad metric name");
        if (line[2] == 'T') {
          const std::string type = sp == std::string::npos ? "" : rest.substr(sp + 1);
          static const std::set<std::string> kTypes = {"counter", "gauge", "histogram", "summary",
                                                       "untyped"};
          if (!kTypes.count(type)) return bad("unknown type");
          if (types.count(name)) return bad("family declared twice");
          if (e.families_.count(name) && !e.families_[name].samples.empty()) {
            return bad("TYPE after the family's samples");
          }
          types[name] = type;
          e.families_[name].type = type;
        } else {
          e.families_[name].help = sp == std::string::npos ? "" : rest.substr(sp + 1);
        }
      }
      continue;
    }
    // name{labels} value [timestamp]
    size_t i = 0;
    while (i < line.size() && IsNameChar(line[i])) ++i;
    Sample s;
    s.name = line.substr(0, i);
    if (!ValidName(s.name, false)) return bad("bad sample name");
    if (i < line.size() && line[i] == '{') {
      ++i;
      while (true) {
        if (i < line.size() && line[i] == '}') { ++i; break; }
        size_t j = i;
        while (j < line.size() && IsNameChar(line[j])) ++j;
        const std::string label = line.substr(i, j - i);
        if (!ValidName(label, true)) return bad("bad label name");
        if (j + 1 >= line.size() || line[j] != '=' || line[j + 1] != '"') return bad("label without =\"");
        j += 2;
        std::string value;
        while (j < line.size() && line[j] != '"') {
          if (line[j] == '\\') {
            if (j + 1 >= line.size()) return bad("dangling escape");
            const char c = line[++j];
            if (c == 'n') value += '\n';
            else if (c == '\\' || c == '"') value += c;
            else return bad("bad escape");
          } else {
            value += line[j];
          }
          ++j;
        }
        if (j >= line.size()) return bad("unterminated label value");
        ++j;
        if (!s.labels.emplace(label, value).second) return bad("label twice");
        i = j;
        if (i < line.size() && line[i] == ',') { ++i; continue; }
        if (i < line.size() && line[i] == '}') { ++i; break; }
        return bad("expected , or }");
      }
    }
    if (i >= line.size() || line[i] != ' ') return bad("no value");
    const std::string rest = line.substr(i + 1);
    const size_t sp = rest.find(' ');
    if (!ParseValue(rest.substr(0, sp), &s.value)) return bad("bad value");
    if (sp != std::string::npos) {
      const std::string ts = rest.substr(sp + 1);
      if (ts.empty() || ts.find_first_not_of("-0123456789") != std::string::npos) return bad("bad timestamp");
    }
    // The family the sample belongs to.
    std::string family;
    for (const char* suffix : {"_bucket", "_sum", "_count", ""}) {
      const std::string base = *suffix ? (EndsWith(s.name, suffix) ? s.name.substr(0, s.name.size() - std::string(suffix).size()) : "") : s.name;
      if (base.empty() || !types.count(base)) continue;
      const std::string& type = types[base];
      const std::string suf = suffix;
      const bool fits = suf.empty() ? (type != "histogram")
                        : suf == "_bucket" ? type == "histogram"
                                           : (type == "histogram" || type == "summary");
      if (fits) { family = base; break; }
    }
    if (family.empty()) return bad("sample of no family declared before it");
    const std::string& type = types[family];
    if (type == "histogram" && EndsWith(s.name, "_bucket") != (s.labels.count("le") > 0)) {
      return bad("histogram bucket without le, or le outside a bucket");
    }
    if (type == "summary" && s.name == family && !s.labels.count("quantile")) return bad("summary sample without quantile");
    if ((type == "counter" || EndsWith(s.name, "_count") || EndsWith(s.name, "_bucket")) &&
        !(s.value >= 0)) {
      return bad("negative or NaN count");
    }
    std::string key = s.name;
    for (const auto& [k, v] : s.labels) key += "|" + k + "=" + v;
    if (!seen_series.insert(key).second) return bad("series twice");
    e.families_[family].samples.push_back(std::move(s));
  }
  // Histograms: per label set (less le), cumulative buckets in le order, +Inf == _count.
  for (const auto& [name, f] : e.families_) {
    if (f.type != "histogram") continue;
    std::map<Labels, std::vector<std::pair<double, double>>> buckets;
    std::map<Labels, double> counts;
    std::map<Labels, bool> sums;
    for (const Sample& s : f.samples) {
      Labels l = s.labels;
      if (s.name == name + "_bucket") {
        double le = 0;
        if (!ParseValue(l["le"], &le)) return absl::InvalidArgumentError(name + ": bad le '" + l["le"] + "'");
        l.erase("le");
        buckets[l].push_back({le, s.value});
      } else if (s.name == name + "_count") {
        counts[l] = s.value;
      } else {
        sums[l] = true;
      }
    }
    for (const auto& [l, b] : buckets) {
      for (size_t k = 1; k < b.size(); ++k) {
        if (!(b[k].first > b[k - 1].first)) return absl::InvalidArgumentError(name + ": le not increasing");
        if (b[k].second < b[k - 1].second) return absl::InvalidArgumentError(name + ": buckets not cumulative");
      }
      if (b.empty() || b.back().first != INFINITY) return absl::InvalidArgumentError(name + ": no +Inf bucket");
      if (!counts.count(l) || counts.at(l) != b.back().second) {
        return absl::InvalidArgumentError(name + ": _count differs from the +Inf bucket");
      }
      if (!sums.count(l)) return absl::InvalidArgumentError(name + ": no _sum");
    }
    if (counts.size() != buckets.size()) return absl::InvalidArgumentError(name + ": _count without buckets");
  }
  return e;
}

bool Exposition::HasSeries(const std::string& name, const Labels& labels) const {
  for (const auto& [family, f] : families_) {
    for (const Sample& s : f.samples) {
      if (s.name == name && s.labels == labels) return true;
    }
  }
  return false;
}

double Exposition::Value(const std::string& name, const Labels& labels) const {
  for (const auto& [family, f] : families_) {
    for (const Sample& s : f.samples) {
      if (s.name == name && s.labels == labels) return s.value;
    }
  }
  return 0;
}

}  // namespace aeropilot::testing
