// The adaptive marcher's step rule (integrators/march_rule.h) fed known
// values: which steps halve, which double, and that a halved point does not
// count towards doubling.
#include <gtest/gtest.h>

#include <vector>

#include "integrators/march_rule.h"

using namespace murk;

namespace {

// Drives the rule as PhotonIntegrator::march does. value(i, hs) is point i's
// value when taken with step hs; returns the step each point was taken with.
template <class F>
std::vector<double> drive(MarchStepRule& rule, double h, int points, const F& value) {
  std::vector<double> taken;
  for (int i = 0; i < points; ++i) {
    double hs = h, v = value(i, hs);
    bool halved = false;
    while (!rule.accept(v, hs)) {
      hs = rule.halve(hs);
      halved = true;
      v = value(i, hs);
    }
    h = rule.next(v, hs, halved, h);
    taken.push_back(hs);
  }
  return taken;
}

}  // namespace

TEST(MarchStepRule, Difference) {
  EXPECT_DOUBLE_EQ(MarchStepRule::difference(1.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(MarchStepRule::difference(1.2, 1.0), 0.2 / 1.2);
  EXPECT_DOUBLE_EQ(MarchStepRule::difference(1.0, 1.2), 0.2 / 1.2);
  EXPECT_DOUBLE_EQ(MarchStepRule::difference(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(MarchStepRule::difference(0.0, 2.0), 1.0);
}

TEST(MarchStepRule, ConstantValuesDoubleEveryThirdPointUpToTheMaximum) {
  MarchStepRule rule(0.1, 0.25, 4.0);
  const auto taken = drive(rule, 1.0, 10, [](int, double) { return 5.0; });
  // Points 0-2 agree (the first has no predecessor and counts), so the
  // fourth point steps 2; three more at 2, then 4, the maximum.
  const std::vector<double> want = {1, 1, 1, 2, 2, 2, 4, 4, 4, 4};
  EXPECT_EQ(taken, want);
}

TEST(MarchStepRule, AJumpHalvesDownToTheStepThatAgrees) {
  MarchStepRule rule(0.1, 0.125, 8.0);
  // Point 1 agrees with point 0 only with a step of at most 0.25: taken at
  // 1, 0.5 (rejected), 0.25 (accepted).
  auto value = [](int i, double hs) { return i == 1 && hs > 0.25 ? 2.0 : 1.0; };
  std::vector<double> taken = drive(rule, 1.0, 6, value);
  // The step stays at 0.25 for the halved point and the three after it (the
  // halved point does not count), then doubles.
  const std::vector<double> want = {1, 0.25, 0.25, 0.25, 0.25, 0.5};
  EXPECT_EQ(taken, want);
}

TEST(MarchStepRule, HalvedPointDoesNotCountAsAgreeing) {
  // Two agreeing points, then a halving: before the fix the halved point
  // was the third agreeing one and the step doubled straight back.
  MarchStepRule rule(0.1, 0.1, 8.0);
  auto value = [](int i, double hs) { return i == 2 && hs > 0.5 ? 3.0 : 1.0; };
  const std::vector<double> taken = drive(rule, 1.0, 4, value);
  EXPECT_EQ(taken[2], 0.5);
  EXPECT_EQ(taken[3], 0.5);  // not 1
  EXPECT_EQ(rule.agreeing(), 1);
}

TEST(MarchStepRule, MinimumStepIsAcceptedWhateverTheChange) {
  MarchStepRule rule(0.1, 0.25, 8.0);
  // Point 1 differs at every step: halved to the minimum and kept there.
  auto value = [](int i, double) { return i == 1 ? 10.0 : 1.0; };
  const std::vector<double> taken = drive(rule, 1.0, 3, value);
  EXPECT_EQ(taken[1], 0.25);
  // Point 2 differs from point 1 too (10 vs 1), at the minimum already.
  EXPECT_EQ(taken[2], 0.25);
  EXPECT_EQ(rule.agreeing(), 0);
}

TEST(MarchStepRule, DisagreementWithoutHalvingResetsTheRun) {
  // At the minimum step a disagreeing point is accepted and ends the run.
  MarchStepRule rule(0.1, 1.0, 8.0);
  const std::vector<double> vals = {1, 1, 2, 2, 2, 2};
  const std::vector<double> taken = drive(rule, 1.0, 6, [&](int i, double) { return vals[size_t(i)]; });
  // Points 0,1 agree; 2 disagrees (run 0); 3,4,5 agree -> doubles after 5.
  const std::vector<double> want = {1, 1, 1, 1, 1, 1};
  EXPECT_EQ(taken, want);
  EXPECT_EQ(rule.agreeing(), 0);  // reset by the doubling after point 5
}

TEST(MarchStepRule, RadianceRuleOnAccumulatedRadiance) {
  // The seed's rule compares accumulated radiance: with a constant source
  // s per unit length the value after the step is L + s hs. Relative change
  // s hs / (L + s hs) shrinks as L grows, so the steps grow along the ray.
  MarchStepRule rule(0.25, 0.01, 1e9);
  double L = 0;
  double h = 1;
  std::vector<double> taken;
  for (int i = 0; i < 40; ++i) {
    double hs = h;
    bool halved = false;
    while (!rule.accept(L + hs, hs)) {
      hs = rule.halve(hs);
      halved = true;
    }
    h = rule.next(L + hs, hs, halved, h);
    L += hs;
    taken.push_back(hs);
  }
  // Point 1: L = 1, value 2 vs 1 (diff 0.5): halved to 0.25 (diff 0.2).
  EXPECT_EQ(taken[0], 1.0);
  EXPECT_EQ(taken[1], 0.25);
  EXPECT_GT(taken.back(), 1.0);
  for (size_t i = 1; i < taken.size(); ++i) {
    const double prev = taken[i - 1];
    EXPECT_TRUE(taken[i] == prev || taken[i] == 2 * prev || taken[i] == 0.5 * prev || taken[i] == 0.25 * prev) << i;
  }
}
