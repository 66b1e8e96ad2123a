#include "core/stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace murk {

const char* statKindName(StatKind kind) {
  switch (kind) {
    case StatKind::Sum: return "sum";
    case StatKind::Max: return "max";
    case StatKind::Distribution: return "distribution";
  }
  return "?";
}

namespace {
// Function-local, so counters defined at namespace scope in any translation
// unit register safely during static initialisation.
std::vector<StatDef>& registry() {
  static std::vector<StatDef> r;
  return r;
}

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(c));
      o += buf;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

// JSON has no NaN or infinity: such a real is null there.
std::string jsonNumber(const std::string& text) {
  return text.find_first_not_of("0123456789+-.e") == std::string::npos ? text : "null";
}

std::string humanBytes(double b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (b >= 1024 && u < 4) b /= 1024, ++u;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %s", b, units[u]);
  return buf;
}
}  // namespace

StatCounter::StatCounter(const char* name, StatKind kind, const char* unit, const char* description) {
  std::vector<StatDef>& r = registry();
  for (const StatDef& d : r)
    if (d.name == name) fail("statistics: the counter ", name, " is defined twice");
  id_ = int(r.size());
  r.push_back({name, kind, unit, description});
}

const std::vector<StatDef>& statCounters() { return registry(); }

StatAccumulator::StatAccumulator() : slots_(registry().size()) {}

void StatAccumulator::merge(const StatAccumulator& other) {
  MURK_CHECK(other.slots_.size() == slots_.size());
  for (size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    const Slot& o = other.slots_[i];
    s.count += o.count;
    s.sum += o.sum;
    s.min = std::min(s.min, o.min);
    s.max = std::max(s.max, o.max);
  }
}

std::string statText(uint64_t v) { return std::to_string(v); }

std::string statText(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

Stat& Statistics::slot(const std::string& name) {
  auto it = std::lower_bound(stats_.begin(), stats_.end(), name,
                             [](const Stat& s, const std::string& n) { return s.name < n; });
  if (it == stats_.end() || it->name != name) {
    it = stats_.insert(it, Stat{});
    it->name = name;
  }
  return *it;
}

void Statistics::addCounters(const StatAccumulator* acc) {
  const std::vector<StatDef>& defs = registry();
  for (size_t i = 0; i < defs.size(); ++i) {
    const StatDef& d = defs[i];
    Stat& s = slot(d.name);
    s = Stat{};
    s.name = d.name;
    s.kind = d.kind;
    s.unit = d.unit;
    s.description = d.description;
    if (!acc) continue;
    MURK_CHECK(acc->slots().size() == defs.size());
    const StatAccumulator::Slot& a = acc->slots()[i];
    switch (d.kind) {
      case StatKind::Sum: s.u = a.sum; break;
      case StatKind::Max: s.u = a.max; break;
      case StatKind::Distribution:
        s.count = a.count;
        s.sum = a.sum;
        s.min = a.count ? a.min : 0;
        s.max = a.count ? a.max : 0;
        break;
    }
  }
}

void Statistics::setInteger(const std::string& name, const std::string& unit, uint64_t value,
                            const std::string& description, bool deterministic, StatKind kind) {
  MURK_CHECK(kind != StatKind::Distribution, name);
  Stat& s = slot(name);
  s.kind = kind;
  s.unit = unit;
  s.description = description;
  s.integer = true;
  s.deterministic = deterministic;
  s.u = value;
  s.d = 0;
}

void Statistics::setReal(const std::string& name, const std::string& unit, double value, const std::string& description,
                         bool deterministic) {
  Stat& s = slot(name);
  s.kind = StatKind::Sum;
  s.unit = unit;
  s.description = description;
  s.integer = false;
  s.deterministic = deterministic;
  s.u = 0;
  s.d = value;
}

void Statistics::erase(const std::string& name) {
  stats_.erase(std::remove_if(stats_.begin(), stats_.end(), [&](const Stat& s) { return s.name == name; }),
               stats_.end());
}

const Stat* Statistics::find(const std::string& name) const {
  auto it = std::lower_bound(stats_.begin(), stats_.end(), name,
                             [](const Stat& s, const std::string& n) { return s.name < n; });
  return it != stats_.end() && it->name == name ? &*it : nullptr;
}

const Stat& Statistics::at(const std::string& name) const {
  const Stat* s = find(name);
  if (!s) fail("statistics: no statistic named ", name);
  return *s;
}

uint64_t Statistics::integer(const std::string& name) const {
  const Stat& s = at(name);
  if (s.kind == StatKind::Distribution || !s.integer) fail("statistics: ", name, " is not an integer sum or max");
  return s.u;
}

double Statistics::real(const std::string& name) const {
  const Stat& s = at(name);
  if (s.kind == StatKind::Distribution) fail("statistics: ", name, " is a distribution");
  return s.integer ? double(s.u) : s.d;
}

namespace {
std::string valueText(const Stat& s) { return s.integer ? statText(s.u) : statText(s.d); }

// A distribution's parts in output order.
std::vector<std::pair<std::string, std::string>> parts(const Stat& s) {
  return {{"count", statText(s.count)},
          {"mean", statText(s.mean())},
          {"min", statText(s.min)},
          {"max", statText(s.max)},
          {"sum", statText(s.sum)}};
}

bool isZero(const Stat& s) {
  if (s.kind == StatKind::Distribution) return s.count == 0;
  return s.integer ? s.u == 0 : s.d == 0;
}
}  // namespace

std::vector<Statistics::Entry> Statistics::flat() const {
  std::vector<Entry> out;
  for (const Stat& s : stats_) {
    if (s.kind != StatKind::Distribution) {
      out.push_back({s.name, valueText(s), s.integer});
      continue;
    }
    for (const auto& [part, text] : parts(s)) out.push_back({s.name + "_" + part, text, part != "mean"});
  }
  return out;
}

std::string Statistics::json() const {
  std::string o = "{\n \"format\": \"murk-stats\",\n \"version\": 1,\n \"stats\": {";
  bool first = true;
  for (const Stat& s : stats_) {
    o += first ? "\n" : ",\n";
    first = false;
    o += "  " + jsonString(s.name) + ": {\"kind\": " + jsonString(statKindName(s.kind)) +
         ", \"unit\": " + jsonString(s.unit) + ", \"integer\": " + (s.integer ? "true" : "false") +
         ", \"deterministic\": " + (s.deterministic ? "true" : "false") +
         ", \"description\": " + jsonString(s.description);
    if (s.kind == StatKind::Distribution) {
      for (const auto& [part, text] : parts(s)) o += ", " + jsonString(part) + ": " + jsonNumber(text);
    } else {
      o += ", \"value\": " + jsonNumber(valueText(s));
    }
    o += "}";
  }
  o += "\n }\n}\n";
  return o;
}

std::string Statistics::summary(bool all) const {
  std::string o;
  char line[512];
  for (const Stat& s : stats_) {
    if (!all && isZero(s)) continue;
    std::string v;
    if (s.kind == StatKind::Distribution) {
      for (const auto& [part, text] : parts(s)) v += (v.empty() ? "" : ", ") + part + " " + text;
      v += " (" + s.unit + " each)";
    } else {
      v = valueText(s) + " " + s.unit;
      if (s.unit == "bytes") v += " (" + humanBytes(s.integer ? double(s.u) : s.d) + ")";
    }
    std::snprintf(line, sizeof line, "  %-36s %s\n", s.name.c_str(), v.c_str());
    o += line;
  }
  return o;
}

}  // namespace murk
