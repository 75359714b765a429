// The statistics of ensembles (db/statistics.h) against values known in closed form or
// computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "db/statistics.h"

namespace cyclo::stats {
namespace {

double relative(double a, double b) {
  return std::fabs(a - b) / std::fabs(b);
}

TEST(Statistics, MeanAndStdAreStableFarFromZero) {
  // 1e9 + {4, 7, 13, 16}: mean 1e9 + 10, variance (36 + 9 + 9 + 36) / 3 = 30. A sum of
  // squares (1e18, spacing 128) would lose the variance entirely.
  const std::vector<double> x = {1e9 + 4, 1e9 + 7, 1e9 + 13, 1e9 + 16};
  const Summary s = summarize(x);
  EXPECT_EQ(s.n, 4);
  EXPECT_EQ(s.mean, 1e9 + 10);
  EXPECT_LT(relative(s.std, std::sqrt(30.0)), 1e-15);
  EXPECT_EQ(s.min, 1e9 + 4);
  EXPECT_EQ(s.max, 1e9 + 16);
  // t(0.975, 3) = 3.182446305284263 (tables).
  EXPECT_LT(relative(s.ci95, 3.182446305284263 * std::sqrt(30.0) / 2), 1e-12);
}

TEST(Statistics, OneValueHasNoSpread) {
  const std::vector<double> x = {2.5};
  const Summary s = summarize(x);
  EXPECT_EQ(s.mean, 2.5);
  EXPECT_TRUE(std::isnan(s.std));
  EXPECT_TRUE(std::isnan(s.ci95));
  EXPECT_EQ(summarize(std::vector<double>{}).n, 0);
}

TEST(Statistics, QuantilesInterpolateLinearlyAsNumpy) {
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.75), 3.25);
  // Positions 1.25, 2.5, 3.75 of the sorted values.
  const std::vector<double> x = {41, 7, 39, 15, 40, 36};
  EXPECT_DOUBLE_EQ(quantile(x, 0.25), 20.25);
  EXPECT_DOUBLE_EQ(quantile(x, 0.5), 37.5);
  EXPECT_DOUBLE_EQ(quantile(x, 0.75), 39.75);
  EXPECT_EQ(quantile(x, 0), 7);
  EXPECT_EQ(quantile(x, 1), 41);
  EXPECT_EQ(quantile({3}, 0.25), 3);
}

TEST(Statistics, LogGammaOfKnownValues) {
  // ln Gamma(1) = ln Gamma(2) = 0, from ln Gamma(15) = 25.19 less ln 14!: a few 1e-15.
  EXPECT_LT(std::fabs(log_gamma(1)), 1e-14);
  EXPECT_LT(std::fabs(log_gamma(2)), 1e-14);
  EXPECT_LT(relative(log_gamma(0.5), 0.5 * std::log(M_PI)), 1e-14);  // Gamma(1/2) = sqrt(pi)
  EXPECT_LT(relative(log_gamma(10), std::log(362880.0)), 1e-14);     // 9!
  EXPECT_LT(relative(log_gamma(500.5), std::lgamma(500.5)), 1e-14);
}

TEST(Statistics, StudentTCdfInClosedForm) {
  for (double t : {-3.0, -0.4, 0.0, 0.7, 2.0, 12.0}) {
    // df = 1 (Cauchy) and df = 2.
    EXPECT_NEAR(t_cdf(t, 1), 0.5 + std::atan(t) / M_PI, 1e-14) << t;
    EXPECT_NEAR(t_cdf(t, 2), 0.5 + t / (2 * std::sqrt(2 + t * t)), 1e-14) << t;
  }
}

TEST(Statistics, StudentTQuantilesInClosedFormAndTables) {
  for (double p : {0.9, 0.95, 0.975, 0.995}) {
    EXPECT_LT(relative(t_quantile(p, 1), std::tan(M_PI * (p - 0.5))), 1e-12) << p;
    EXPECT_LT(relative(t_quantile(p, 2), (2 * p - 1) / std::sqrt(2 * p * (1 - p))), 1e-12) << p;
    const double a = 4 * p * (1 - p), q = std::cos(std::acos(std::sqrt(a)) / 3) / std::sqrt(a);
    EXPECT_LT(relative(t_quantile(p, 4), 2 * std::sqrt(q - 1)), 1e-12) << p;
  }
  EXPECT_LT(relative(t_quantile(0.975, 10), 2.228138851986274), 1e-12);
  EXPECT_LT(relative(t_quantile(0.975, 30), 2.042272456301238), 1e-12);
  EXPECT_LT(relative(t_quantile(0.95, 10), 1.812461122811676), 1e-12);
  EXPECT_LT(relative(t_quantile(0.975, 1000), 1.962339081), 1e-9);
  EXPECT_EQ(t_quantile(0.025, 7), -t_quantile(0.975, 7));
}

TEST(Statistics, WelchTestOfEqualGroups) {
  // n = 3, s = 1 each: df = 2 (n - 1) = 4, se = sqrt(2/3); the df-4 cdf in closed form.
  const Summary a{3, 11, 1, 0, 0, 0}, b{3, 10, 1, 0, 0, 0};
  const Welch w = welch(a, b);
  EXPECT_DOUBLE_EQ(w.difference, 1);
  EXPECT_DOUBLE_EQ(w.df, 4);
  EXPECT_DOUBLE_EQ(w.se, std::sqrt(2.0 / 3));
  const double t = w.t, x = t * t / 4;
  const double cdf = 0.5 + 0.375 * (t / std::sqrt(1 + x)) * (1 - t * t / (12 * (1 + x)));
  EXPECT_NEAR(w.p, 2 * (1 - cdf), 1e-14);
}

TEST(Statistics, HolmStepsDown) {
  // Sorted 0.005 <= 0.05/4, 0.01 <= 0.05/3, 0.03 > 0.05/2: the first two only.
  const std::vector<double> p = {0.01, 0.04, 0.03, 0.005};
  EXPECT_EQ(holm(p, 0.05), (std::vector<bool>{true, false, false, true}));
  EXPECT_EQ(holm(std::vector<double>{0.2}, 0.05), (std::vector<bool>{false}));
}

TEST(Statistics, EquivalenceByTwoOneSidedTests) {
  // 90% interval: difference 1 +- t(0.95, 4) sqrt(2/3).
  const Summary a{3, 11, 1, 0, 0, 0}, b{3, 10, 1, 0, 0, 0};
  const double half = t_quantile(0.95, 4) * std::sqrt(2.0 / 3);
  const Equivalence wide = tost(a, b, 1 + half + 1e-9, 0.05);
  EXPECT_TRUE(wide.equivalent);
  EXPECT_DOUBLE_EQ(wide.low, 1 - half);
  EXPECT_FALSE(tost(a, b, 1 + half - 1e-9, 0.05).equivalent);
  // No spread: the difference itself.
  const Summary c{3, 5, 0, 0, 0, 0}, d{3, 5, 0, 0, 0, 0};
  EXPECT_TRUE(tost(c, d, 0, 0.05).equivalent);
}

}  // namespace
}  // namespace cyclo::stats
