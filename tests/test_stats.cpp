// The statistics registry (core/stats.h): exact per-thread merges, the flat
// names of distributions, one text per value in every output, and a render's
// counters equal for any thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/stats.h"
#include "render/metadata.h"
#include "test_util.h"

namespace murk {
namespace {

const StatCounter kTestSum("test.sum", StatKind::Sum, "things", "a test counter");
const StatCounter kTestMax("test.max", StatKind::Max, "things", "a test maximum");
const StatCounter kTestDist("test.dist", StatKind::Distribution, "steps", "a test distribution");

TEST(Stats, RegistryHoldsTheIntegratorCountersOnce) {
  std::set<std::string> names;
  for (const StatDef& d : statCounters()) EXPECT_TRUE(names.insert(d.name).second) << d.name << " twice";
  for (const char* n : {"rays", "camera_paths", "scatter_events", "samples", "nan_samples", "pixel_samples_max",
                        "march_steps", "march_halvings", "photons_per_lookup", "cache_lookups"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_THROW(StatCounter("rays", StatKind::Sum, "rays", "again"), Error);
}

TEST(Stats, MergeIsExactWhateverTheSplit) {
  // One accumulator over values 0..999, and the same values split over
  // three accumulators in a scattered order: identical after the merge.
  StatAccumulator one, parts[3];
  for (uint64_t v = 0; v < 1000; ++v) {
    one.add(kTestSum, v);
    one.max(kTestMax, (v * 7919) % 1000);
    one.sample(kTestDist, v % 37);
    StatAccumulator& p = parts[(v * 31) % 3];
    p.add(kTestSum, v);
    p.max(kTestMax, (v * 7919) % 1000);
    p.sample(kTestDist, v % 37);
  }
  StatAccumulator merged;
  for (int i : {2, 0, 1}) merged.merge(parts[i]);
  Statistics a, b;
  a.addCounters(&one);
  b.addCounters(&merged);
  EXPECT_EQ(a.integer("test.sum"), 999u * 1000u / 2);
  EXPECT_EQ(a.integer("test.max"), 999u);
  const Stat& d = a.at("test.dist");
  EXPECT_EQ(d.count, 1000u);
  EXPECT_EQ(d.min, 0u);
  EXPECT_EQ(d.max, 36u);
  ASSERT_EQ(a.flat().size(), b.flat().size());
  for (size_t i = 0; i < a.flat().size(); ++i) {
    EXPECT_EQ(a.flat()[i].key, b.flat()[i].key);
    EXPECT_EQ(a.flat()[i].text, b.flat()[i].text) << a.flat()[i].key;
  }
}

TEST(Stats, FlatNamesTextsAndJson) {
  StatAccumulator acc;
  for (uint64_t v : {3, 5, 10}) acc.sample(kTestDist, v);
  Statistics s;
  s.addCounters(&acc);
  s.setReal("test.seconds", "s", 1.0 / 3.0, "a time", false);
  s.setReal("test.nan", "s", std::nan(""), "not a number");
  std::map<std::string, std::string> flat;
  for (const auto& e : s.flat()) flat[e.key] = e.text;
  EXPECT_EQ(flat.at("test.dist_count"), "3");
  EXPECT_EQ(flat.at("test.dist_sum"), "18");
  EXPECT_EQ(flat.at("test.dist_mean"), "6");
  EXPECT_EQ(flat.at("test.dist_min"), "3");
  EXPECT_EQ(flat.at("test.dist_max"), "10");
  EXPECT_EQ(flat.at("test.seconds"), "0.333333");
  EXPECT_EQ(flat.count("test.dist"), 0u);
  const std::string j = s.json();
  EXPECT_NE(
      j.find("\"test.seconds\": {\"kind\": \"sum\", \"unit\": \"s\", \"integer\": false, \"deterministic\": false"),
      std::string::npos)
      << j;
  EXPECT_NE(j.find("\"count\": 3, \"mean\": 6, \"min\": 3, \"max\": 10, \"sum\": 18"), std::string::npos) << j;
  EXPECT_NE(j.find("\"value\": null"), std::string::npos) << "JSON has no NaN: " << j;
  // The summary leaves zero statistics out unless asked.
  EXPECT_EQ(s.summary(false).find("test.sum"), std::string::npos);
  EXPECT_NE(s.summary(true).find("test.sum"), std::string::npos);
  EXPECT_NE(s.summary(false).find("count 3, mean 6, min 3, max 10, sum 18 (steps each)"), std::string::npos);
  EXPECT_THROW(s.integer("test.dist"), Error);
  EXPECT_THROW(s.integer("no.such"), Error);
}

// A photon render's counters (caches off) are the same at 1 and 2 threads, non-zero
// where the scene makes them count, and the EXR header holds them as flat()
// gives them.
TEST(Stats, PhotonRenderCountersAreThreadIndependent) {
  const std::string scene = R"({
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [12, 10]},
    "lights": [{"type": "point", "position": [0, 2, 2], "intensity": 4}],
    "media": [{"type": "homogeneous", "min": [-0.6, -0.6, -0.6], "max": [0.6, 0.6, 0.6], "sigma_s": 1.5}],
    "render": {"integrator": "photon", "spp": 2, "photons": {"volume": 2000}, "gather": {"cache": false}}})";
  const RenderResult a = test::renderJson(scene, ".", 1), b = test::renderJson(scene, ".", 2);
  for (const Stat& s : a.stats.all()) {
    if (!s.deterministic) continue;
    const Stat& t = b.stats.at(s.name);
    EXPECT_EQ(s.u, t.u) << s.name;
    EXPECT_EQ(s.d, t.d) << s.name;
    EXPECT_EQ(s.count, t.count) << s.name;
    EXPECT_EQ(s.sum, t.sum) << s.name;
    EXPECT_EQ(s.min, t.min) << s.name;
    EXPECT_EQ(s.max, t.max) << s.name;
  }
  EXPECT_GT(a.stats.at("march_steps").count, 0u);
  EXPECT_GT(a.stats.at("photons_per_lookup").count, 0u);  // no caches: every estimate gathers photons
  EXPECT_EQ(a.stats.integer("cache_lookups"), 0u);
  EXPECT_EQ(a.stats.integer("samples"), 12u * 10u * 2u);
  EXPECT_GT(a.stats.integer("photons.volume.stored"), 0u);
  const SceneDesc desc = parseSceneText(scene, "test.json", ".");
  const auto meta = renderMetadata(desc, a, "scene.json");
  for (const auto& e : a.stats.flat()) EXPECT_EQ(meta.at("murk:stats:" + e.key), e.text) << e.key;
  EXPECT_EQ(meta.at("murk:render_time"), meta.at("murk:stats:render_seconds"));
}

}  // namespace
}  // namespace murk
