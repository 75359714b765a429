// Statistics of an ensemble's members (MODEL.md §10): the summary of a design point, the
// Student t distribution, Welch's test with Holm's correction, and the two one-sided tests
// of equivalence. Built from IEEE basic operations, sqrt and engine/detmath only (no libm
// transcendentals in cyclo, §9), so the t table written into a database is the same bits
// on every machine. In db/ because the statistics views need the t table; the runner's
// compare and repro use the rest.
#pragma once

#include <span>
#include <vector>

namespace cyclo::stats {

// n values' mean, sample standard deviation (n - 1, two-pass: a metric's spread can be
// 1e-7 of its value), min, max and the half-width of the 95% confidence interval of the
// mean, t(0.975, n - 1) s / sqrt(n). NaN where undefined (std and ci95 for n < 2).
struct Summary {
  long long n = 0;
  double mean = 0, std = 0, min = 0, max = 0, ci95 = 0;
};
Summary summarize(std::span<const double> x);

// The p-quantile of x by linear interpolation between order statistics (numpy's default):
// position p (n - 1) of the sorted values. NaN for no values.
double quantile(std::vector<double> x, double p);

// ln Gamma(x), x > 0; the regularized incomplete beta function I_x(a, b).
double log_gamma(double x);
double incomplete_beta(double a, double b, double x);

// Student t with df > 0 degrees of freedom (not necessarily whole: Welch's df is not).
double t_cdf(double t, double df);
double t_quantile(double p, double df);  // 0 < p < 1

// Welch's t test of mean(a) = mean(b): the difference of the means, its standard error,
// the Welch-Satterthwaite degrees of freedom, t, and the two-sided p value. Both need
// n >= 2 and not both zero variance (zero variance in both is a test of equality, §10).
struct Welch {
  double difference = 0, se = 0, df = 0, t = 0, p = 1;
};
Welch welch(const Summary& a, const Summary& b);

// Holm's step-down correction: which of the p values are significant with the
// family-wise error rate alpha.
std::vector<bool> holm(std::span<const double> p, double alpha);

// Two one-sided tests at level alpha: the 1 - 2 alpha Welch confidence interval of
// mean(a) - mean(b), and whether it lies within +-margin (then a and b are equivalent).
struct Equivalence {
  double low = 0, high = 0;
  bool equivalent = false;
};
Equivalence tost(const Summary& a, const Summary& b, double margin, double alpha);

}  // namespace cyclo::stats
