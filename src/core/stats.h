// Render statistics: one registry (issue 12 item 5). Every statistic has a
// name, a kind (sum, max or distribution) and a unit, and every output (the
// EXR header's murk:stats:* attributes, the CLI summary, `murk render
// --stats-json`, Python's RenderResult.stats) is written from one
// `Statistics` by the functions below, so they hold the same numbers as the
// same text.
//
// Counters the integrators accumulate are defined once, where they are
// counted, at namespace scope:
//
//   const StatCounter kMarchHalvings("march_halvings", StatKind::Sum, "steps", "steps halved by the step control");
//   ...  ts.stats.add(kMarchHalvings);
//
// Each thread adds into its own StatAccumulator (in ThreadState); the render
// loop merges them. The accumulators hold integers only, so the totals do
// not depend on the thread count or the scheduling.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace murk {

enum class StatKind {
  Sum,           // the total over the render
  Max,           // the largest value seen
  Distribution,  // count, sum, mean, min and max of one value per event (steps per march ray)
};
const char* statKindName(StatKind kind);

// A registered counter (an index into the registry).
class StatCounter {
 public:
  StatCounter(const char* name, StatKind kind, const char* unit, const char* description);
  int id() const { return id_; }

 private:
  int id_;
};

struct StatDef {
  std::string name;
  StatKind kind;
  std::string unit, description;
};
// Every counter defined so far, in definition order (all of them once main runs).
const std::vector<StatDef>& statCounters();

// One thread's accumulators for every registered counter.
class StatAccumulator {
 public:
  struct Slot {
    uint64_t count = 0, sum = 0, min = UINT64_MAX, max = 0;
  };
  StatAccumulator();
  void add(const StatCounter& c, uint64_t n = 1) { slot(c).sum += n; }  // Sum
  void max(const StatCounter& c, uint64_t v) {                          // Max
    Slot& s = slot(c);
    if (v > s.max) s.max = v;
  }
  void sample(const StatCounter& c, uint64_t v) {  // Distribution: one event's value
    Slot& s = slot(c);
    ++s.count;
    s.sum += v;
    if (v < s.min) s.min = v;
    if (v > s.max) s.max = v;
  }
  void merge(const StatAccumulator& other);
  const std::vector<Slot>& slots() const { return slots_; }

 private:
  Slot& slot(const StatCounter& c) { return slots_[size_t(c.id())]; }
  std::vector<Slot> slots_;
};

// One statistic of a finished render.
struct Stat {
  std::string name;
  StatKind kind = StatKind::Sum;
  std::string unit, description;
  bool integer = true;        // a count (exact), else a real number
  bool deterministic = true;  // false for timings and memory: they vary from run to run
  // Sum and Max: the value. Distribution: the count of events and the sum,
  // min and max of their values (min = max = 0 when there were none).
  uint64_t u = 0;  // integer value
  double d = 0;    // real value
  uint64_t count = 0, sum = 0, min = 0, max = 0;
  double mean() const { return count ? double(sum) / double(count) : 0.0; }
};

// The statistics of one render, in name order.
class Statistics {
 public:
  // Every registered counter, from the merged accumulators (zero when
  // `acc` is null, so every output lists the whole registry).
  void addCounters(const StatAccumulator* acc);
  // Values known once (timings, photon counts); replace an existing entry of that name.
  void setInteger(const std::string& name, const std::string& unit, uint64_t value, const std::string& description,
                  bool deterministic = true, StatKind kind = StatKind::Sum);
  void setReal(const std::string& name, const std::string& unit, double value, const std::string& description,
               bool deterministic = true);
  void erase(const std::string& name);

  const std::vector<Stat>& all() const { return stats_; }
  const Stat* find(const std::string& name) const;
  const Stat& at(const std::string& name) const;  // throws murk::Error naming it
  bool has(const std::string& name) const { return find(name) != nullptr; }
  // The value of a Sum or Max statistic (integer() refuses a real one).
  uint64_t integer(const std::string& name) const;
  double real(const std::string& name) const;

  // Flat (key, text) entries: a Sum or Max statistic gives (name, value); a
  // distribution gives name_count, name_sum, name_mean, name_min, name_max.
  // The EXR header's murk:stats:KEY attributes and Python's
  // RenderResult.stats are exactly these; the summary and the JSON use the
  // same text.
  struct Entry {
    std::string key, text;
    bool integer;  // the text is an integer (a count), else a real number
  };
  std::vector<Entry> flat() const;
  // The `murk render --stats-json` document (schema in docs/statistics.md).
  std::string json() const;
  // The CLI summary's lines (two-space indent, one statistic per line);
  // zero statistics only when `all`.
  std::string summary(bool all) const;

 private:
  Stat& slot(const std::string& name);
  std::vector<Stat> stats_;
};

// The one text of a value in every output: integers in decimal, reals with
// 6 significant digits (%.6g).
std::string statText(uint64_t v);
std::string statText(double v);

}  // namespace murk
