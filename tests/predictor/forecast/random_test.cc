// Tests predictor/src/forecast/random.cc: the ziggurat draws are standard normal (moments, the
// CDF at several points, the tails beyond the ziggurat's edge R = 3.65) and follow the seed.
#include "foresight/predictor/random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace foresight {
namespace {

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Next() and Fill() take different paths to their bits; both must be standard normal.
class NormalRngDistributionTest : public ::testing::TestWithParam<bool> {};

TEST_P(NormalRngDistributionTest, MomentsAndCdfMatchTheStandardNormal) {
  NormalRng rng(42);
  const int n = 2'000'000;
  std::vector<double> draws(n);
  if (GetParam()) {
    rng.Fill(draws.data(), 1000);  // a short call and an odd-sized one: block and lane edges
    rng.Fill(draws.data() + 1000, n - 1000);
  } else {
    for (double& z : draws) z = rng.Next();
  }
  const std::vector<double> points = {-4.0, -3.8, -3.6, -2.5, -1.0, -0.3, 0.0,
                                      0.7,  1.5,  3.0,  3.6,  3.8,  4.0};
  std::vector<long> below(points.size(), 0);
  double sum = 0, sum2 = 0, sum3 = 0, sum4 = 0;
  for (const double z : draws) {
    sum += z;
    sum2 += z * z;
    sum3 += z * z * z;
    sum4 += z * z * z * z;
    for (std::size_t k = 0; k < points.size(); ++k) below[k] += z < points[k];
  }
  // Standard errors with n = 2e6: mean 7e-4, variance 1e-3, skewness 1.7e-3, kurtosis 3.5e-3.
  EXPECT_NEAR(sum / n, 0.0, 4e-3);
  EXPECT_NEAR(sum2 / n, 1.0, 6e-3);
  EXPECT_NEAR(sum3 / n, 0.0, 1e-2);
  EXPECT_NEAR(sum4 / n, 3.0, 3e-2);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double p = NormalCdf(points[k]);
    const double se = std::sqrt(p * (1 - p) / n);
    EXPECT_NEAR(static_cast<double>(below[k]) / n, p, 5 * se + 1e-7) << "at " << points[k];
  }
}

INSTANTIATE_TEST_SUITE_P(NextAndFill, NormalRngDistributionTest, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "Fill" : "Next"; });

TEST(NormalRngTest, SameSeedSameStreamOtherSeedOtherStream) {
  NormalRng a(7), b(7), c(8);
  int equal_ac = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.Next();
    EXPECT_EQ(x, b.Next());
    equal_ac += x == c.Next();
  }
  EXPECT_EQ(equal_ac, 0);
}

TEST(NormalRngTest, FillFollowsTheSeedAndLeavesNoGaps) {
  NormalRng a(9), b(9), c(10);
  std::vector<double> x(1003, NAN), y(1003, NAN), z(1003, NAN);
  a.Fill(x.data(), 1003);
  b.Fill(y.data(), 1003);
  c.Fill(z.data(), 1003);
  int equal_xz = 0;
  for (int i = 0; i < 1003; ++i) {
    ASSERT_TRUE(std::isfinite(x[i])) << "draw " << i;
    ASSERT_EQ(x[i], y[i]) << "draw " << i;
    equal_xz += x[i] == z[i];
  }
  EXPECT_EQ(equal_xz, 0);
  // The vector lanes are not the scalar stream: the first draws of Fill and Next differ.
  NormalRng d(9);
  EXPECT_NE(x[0], d.Next());
}

TEST(SplitMix64Test, MatchesTheReferenceSequence) {
  // The first outputs of splitmix64 seeded with 0 (Vigna's reference splitmix64.c).
  EXPECT_EQ(SplitMix64(0), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(SplitMix64(0x9e3779b97f4a7c15ULL), 0x6e789e6aa1b965f4ULL);
}

TEST(Xoshiro256Test, OpenUnitIsStrictlyInside) {
  Xoshiro256 bits(1);
  double lo = 1, hi = 0;
  for (int i = 0; i < 100000; ++i) {
    const double u = bits.NextOpenUnit();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1 - 1e-3);
}

}  // namespace
}  // namespace foresight
