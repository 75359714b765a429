#include "db/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "engine/detmath.h"

namespace cyclo::stats {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The continued fraction of I_x(a, b) (modified Lentz), converging for x < (a+1)/(a+b+2).
double beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-16;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::fabs(d) < tiny) d = tiny;
  d = 1 / d;
  double f = d;
  for (int m = 1; m <= 10000; ++m) {
    // The even and the odd term of step m.
    for (int odd = 0; odd < 2; ++odd) {
      const double num = odd ? -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
                             : m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m));
      d = 1 + num * d;
      if (std::fabs(d) < tiny) d = tiny;
      c = 1 + num / c;
      if (std::fabs(c) < tiny) c = tiny;
      d = 1 / d;
      const double delta = c * d;
      f *= delta;
      if (odd && std::fabs(delta - 1) < eps) return f;
    }
  }
  return f;
}

}  // namespace

Summary summarize(std::span<const double> x) {
  Summary s;
  s.n = static_cast<long long>(x.size());
  if (x.empty()) return {0, kNaN, kNaN, kNaN, kNaN, kNaN};
  double sum = 0;
  for (double v : x) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  double squares = 0;
  for (double v : x) squares += (v - s.mean) * (v - s.mean);
  s.min = *std::min_element(x.begin(), x.end());
  s.max = *std::max_element(x.begin(), x.end());
  if (s.n < 2) {
    s.std = s.ci95 = kNaN;
    return s;
  }
  s.std = std::sqrt(squares / static_cast<double>(s.n - 1));
  s.ci95 =
      t_quantile(0.975, static_cast<double>(s.n - 1)) * s.std / std::sqrt(static_cast<double>(s.n));
  return s;
}

double quantile(std::vector<double> x, double p) {
  if (x.empty()) return kNaN;
  std::sort(x.begin(), x.end());
  const double position = p * static_cast<double>(x.size() - 1);
  const size_t below = static_cast<size_t>(position);
  if (below + 1 >= x.size()) return x.back();
  const double fraction = position - static_cast<double>(below);
  return x[below] + fraction * (x[below + 1] - x[below]);
}

double log_gamma(double x) {
  // Up to x >= 15 by Gamma(x + 1) = x Gamma(x), then Stirling's series (its next term,
  // 691 / (360360 x^11), is below 2e-16 there).
  double shift = 1;
  while (x < 15) shift *= x, x += 1;
  const double r = 1 / x, r2 = r * r;
  const double series =
      r * (1.0 / 12 - r2 * (1.0 / 360 - r2 * (1.0 / 1260 - r2 * (1.0 / 1680 - r2 / 1188))));
  constexpr double half_log_two_pi = 0.91893853320467274178;
  return (x - 0.5) * dm::log(x) - x + half_log_two_pi + series - dm::log(shift);
}

double incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front =
      dm::exp(log_gamma(a + b) - log_gamma(a) - log_gamma(b) + a * dm::log(x) + b * dm::log(1 - x));
  if (x < (a + 1) / (a + b + 2)) return front * beta_fraction(a, b, x) / a;
  return 1 - front * beta_fraction(b, a, 1 - x) / b;
}

double t_cdf(double t, double df) {
  // P(|T| > t) = I_{df / (df + t^2)}(df / 2, 1 / 2).
  const double tail = 0.5 * incomplete_beta(0.5 * df, 0.5, df / (df + t * t));
  return t > 0 ? 1 - tail : tail;
}

double t_quantile(double p, double df) {
  if (p == 0.5) return 0;
  if (p < 0.5) return -t_quantile(1 - p, df);
  // Bisection on t > 0 (the cdf is monotone); 1e7 bounds every quantile up to p = 1 - 1e-12
  // at df >= 1.
  double lo = 0, hi = 1e7;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (t_cdf(mid, df) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Welch welch(const Summary& a, const Summary& b) {
  Welch w;
  w.difference = a.mean - b.mean;
  const double va = a.std * a.std / static_cast<double>(a.n);
  const double vb = b.std * b.std / static_cast<double>(b.n);
  w.se = std::sqrt(va + vb);
  w.df = (va + vb) * (va + vb) /
         (va * va / static_cast<double>(a.n - 1) + vb * vb / static_cast<double>(b.n - 1));
  w.t = w.difference / w.se;
  w.p = 2 * t_cdf(-std::fabs(w.t), w.df);
  return w;
}

std::vector<bool> holm(std::span<const double> p, double alpha) {
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  std::vector<bool> significant(p.size(), false);
  const double m = static_cast<double>(p.size());
  for (size_t rank = 0; rank < order.size(); ++rank) {
    if (!(p[order[rank]] <= alpha / (m - static_cast<double>(rank)))) break;
    significant[order[rank]] = true;
  }
  return significant;
}

Equivalence tost(const Summary& a, const Summary& b, double margin, double alpha) {
  Equivalence e;
  const double difference = a.mean - b.mean;
  if (a.std == 0 && b.std == 0) {
    e.low = e.high = difference;
  } else {
    const Welch w = welch(a, b);
    const double half = t_quantile(1 - alpha, w.df) * w.se;
    e.low = difference - half;
    e.high = difference + half;
  }
  e.equivalent = e.low >= -margin && e.high <= margin;
  return e;
}

}  // namespace cyclo::stats
