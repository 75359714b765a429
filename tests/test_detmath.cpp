// cyclo::dm against glibc (MODEL.md §9): max error in ulps over many fixed-seed random
// points per range, special values, identities, and the exact fast paths of pow.
//
// The inputs come from the raw bits of std::mt19937_64 (whose output the standard fixes),
// not from std::uniform_real_distribution (whose algorithm it does not), so every machine
// tests the same points. dm is faithful (error < 1 ulp) and glibc is within ~0.5 ulp of
// the true value, so they can differ by at most 1 ulp; that is the bound asserted, except
// for pow's fast paths, whose error is that of the expression they stand for.
#include "engine/detmath.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>

namespace dm = cyclo::dm;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMinSub = std::numeric_limits<double>::denorm_min();
constexpr double kMax = std::numeric_limits<double>::max();
constexpr int kN = 200000;  // points per range

// Distance in representable doubles (+0 and -0 count as equal); NaN == NaN.
std::int64_t ulp_diff(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b) ? 0 : INT64_MAX;
  auto key = [](double d) {
    auto i = std::bit_cast<std::int64_t>(d);
    return i < 0 ? INT64_MIN - i : i;  // monotone in d
  };
  std::int64_t d = key(a) - key(b);
  return d < 0 ? -d : d;
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint64_t seed) : g(seed) {}
  double unit() { return static_cast<double>(g() >> 11) * 0x1p-53; }  // [0, 1)
  double uni(double a, double b) { return a + (b - a) * unit(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(g() % static_cast<std::uint64_t>(hi - lo + 1)); }
  double sign() { return (g() & 1) ? -1.0 : 1.0; }
  // |result| log-uniform in [2^e0, 2^(e1+1)); below 2^-1022 ldexp makes it subnormal.
  double logu(int e0, int e1) {
    double m = 1 + unit();  // (sequenced: the order of operands' evaluation is unspecified)
    return std::ldexp(m, integer(e0, e1));
  }
  double slogu(int e0, int e1) {  // random sign
    double s = sign();
    return s * logu(e0, e1);
  }
};

struct In {
  double x, y;
};

// Max ulp distance between dm and the reference over n generated inputs; fails above
// `bound` naming the worst input, and prints the max for the record.
void expect_max_ulps(const std::string& what, std::int64_t bound, int n, const std::function<In()>& gen,
                     const std::function<double(In)>& got, const std::function<double(In)>& want) {
  std::int64_t worst = 0;
  In at{0, 0};
  double g_at = 0, w_at = 0;
  for (int i = 0; i < n; ++i) {
    In in = gen();
    double a = got(in), b = want(in);
    std::int64_t u = ulp_diff(a, b);
    if (u > worst) worst = u, at = in, g_at = a, w_at = b;
  }
  std::printf("[ max ulp  ] %-40s %lld\n", what.c_str(), static_cast<long long>(worst));
  EXPECT_LE(worst, bound) << what << " at x=" << std::hexfloat << at.x << " y=" << at.y << ": got " << g_at
                          << ", libm " << w_at;
}

void expect1(const std::string& what, std::int64_t bound, const std::function<double()>& gen,
             double (*f)(double), double (*ref)(double), int n = kN) {
  expect_max_ulps(
      what, bound, n, [&] { return In{gen(), 0}; }, [&](In in) { return f(in.x); },
      [&](In in) { return ref(in.x); });
}

double lsin(double x) { return std::sin(x); }
double lcos(double x) { return std::cos(x); }
double latan(double x) { return std::atan(x); }
double lexp(double x) { return std::exp(x); }
double llog(double x) { return std::log(x); }

// The double nearest k pi/2 and a few neighbours: where range reduction cancels most.
double near_multiple_of_pio2(Rng& r, double kmax) {
  double k = std::floor(r.uni(1, kmax));
  double x = k * (dm::pi / 2);
  for (int d = r.integer(-4, 4); d != 0; d += d > 0 ? -1 : 1) x = std::nextafter(x, d > 0 ? kInf : 0.0);
  return x;
}

}  // namespace

// ---- sin, cos, sincos --------------------------------------------------------------------

TEST(DetMath, SinCosMatchLibmWithinOneUlp) {
  Rng r(1);
  struct Range {
    const char* name;
    std::function<double()> gen;
  } ranges[] = {
      {"[-pi/4, pi/4]", [&] { return r.uni(-0.7854, 0.7854); }},
      {"[-10, 10]", [&] { return r.uni(-10, 10); }},
      {"[-1e5, 1e5]", [&] { return r.uni(-1e5, 1e5); }},
      {"[-2^20, 2^20] (Cody-Waite)", [&] { return r.uni(-0x1p20, 0x1p20); }},
      {"|x| in [2^20, 2^60] (Payne-Hanek)", [&] { return r.slogu(20, 59); }},
      {"|x| log-uniform, all finite", [&] { return r.slogu(-1074, 1023); }},
      {"|x| < 2^-20", [&] { return r.slogu(-1074, -21); }},
      {"near k pi/2, k < 2^20", [&] { return near_multiple_of_pio2(r, 0x1p20); }},
      {"near k pi/2, k < 2^30", [&] { return near_multiple_of_pio2(r, 0x1p30); }},
  };
  for (auto& rg : ranges) {
    expect1(std::string("sin ") + rg.name, 1, rg.gen, dm::sin, lsin);
    expect1(std::string("cos ") + rg.name, 1, rg.gen, dm::cos, lcos);
  }
}

TEST(DetMath, SinCosHardReductionCases) {
  // x, sin x, cos x correctly rounded, from Python's decimal module at 700 digits with pi by
  // Machin's formula. First: 6381956970095103 * 2^797, the double closest to a multiple of
  // pi/2 (|r| = 4.7e-19; Muller, "Elementary Functions"), where glibc 2.36's cos is 8 ulp
  // off; then doubles next to multiples of pi/4, the ends of the Cody-Waite range, DBL_MAX,
  // 1e22, and the doubles nearest k pi/2 with the smallest relative remainder, k < 2e5.
  struct Case {
    double x, s, c;
  } cases[] = {
    {0x1.6ac5b262ca1ffp+849, 0x1.0000000000000p+0, -0x1.14ae72e6ba22fp-61},
    {0x1.921fb54442d18p+0, 0x1.0000000000000p+0, 0x1.1a62633145c07p-54},
    {0x1.921fb54442d19p+0, 0x1.0000000000000p+0, -0x1.72cece675d1fdp-53},
    {0x1.921fb54442d18p+1, 0x1.1a62633145c07p-53, -0x1.0000000000000p+0},
    {0x1.921fb54442d18p+2, -0x1.1a62633145c07p-52, 0x1.0000000000000p+0},
    {0x1.2d97c7f3321d2p+1, 0x1.6a09e667f3bcdp-1, -0x1.6a09e667f3bccp-1},
    {0x1.fffffffffffffp+1023, 0x1.452fc98b34e97p-8, -0x1.fffe62ecfab75p-1},
    {0x1.0000000000000p+20, 0x1.526ccb2fc8656p-2, 0x1.e33ada92fe2aep-1},
    {0x1.fffffffffffffp+19, 0x1.526ccb2de52a8p-2, 0x1.e33ada9352c61p-1},
    {0x1.921fb54442d18p-1, 0x1.6a09e667f3bccp-1, 0x1.6a09e667f3bcdp-1},
    {0x1.921fb54442d19p-1, 0x1.6a09e667f3bcdp-1, 0x1.6a09e667f3bccp-1},
    {0x1.0f42400000000p+66, -0x1.e1be8ccddfb4ap-2, 0x1.c3cd2f5787d82p-1},
    {0x1.0f0cf064dd592p+73, -0x1.b453ab76bf397p-1, 0x1.0be2cef01c8f4p-1},
    {0x1.32cbd0fba43a7p+17, -0x1.2ab89826c3c3bp-36, 0x1.0000000000000p+0},
    {0x1.bf9b3c6059d24p+17, 0x1.0000000000000p+0, 0x1.6c8132f84c309p-52},
    {0x1.65a1dd290660fp+16, 0x1.0000000000000p+0, 0x1.049c6e4971285p-52},
    {0x1.65a1dd290660fp+17, 0x1.049c6e4971285p-51, -0x1.0000000000000p+0},
    {0x1.0dec1da5fa53fp+18, -0x1.d626fccfc2601p-51, -0x1.0000000000000p+0},
    {0x1.67e57cdd4dc54p+15, -0x1.0000000000000p+0, 0x1.396f53352c401p-53},
    {0x1.c1dedc14a1369p+17, -0x1.0000000000000p+0, 0x1.87cb280277501p-51},
  };
  for (const Case& t : cases) {
    EXPECT_LE(ulp_diff(dm::sin(t.x), t.s), 1) << std::hexfloat << t.x;
    EXPECT_LE(ulp_diff(dm::cos(t.x), t.c), 1) << std::hexfloat << t.x;
    EXPECT_LE(ulp_diff(dm::sin(-t.x), -t.s), 1) << std::hexfloat << t.x;
    EXPECT_LE(ulp_diff(dm::cos(-t.x), t.c), 1) << std::hexfloat << t.x;
  }
}

TEST(DetMath, SinCosIdentitiesAndSpecialValues) {
  Rng r(2);
  for (int i = 0; i < kN; ++i) {
    double x = i % 2 ? r.uni(-1e5, 1e5) : r.slogu(-60, 1023);
    double s = dm::sin(x), c = dm::cos(x);
    ASSERT_TRUE(same_bits(dm::sin(-x), -s)) << std::hexfloat << x;  // odd, exactly
    ASSERT_TRUE(same_bits(dm::cos(-x), c)) << std::hexfloat << x;   // even, exactly
    ASSERT_LE(std::fabs(s), 1.0);
    ASSERT_LE(std::fabs(c), 1.0);
    ASSERT_NEAR(s * s + c * c, 1.0, 0x1p-51) << std::hexfloat << x;
    double ss, cc;
    dm::sincos(x, &ss, &cc);  // one reduction, same bits
    ASSERT_TRUE(same_bits(ss, s) && same_bits(cc, c)) << std::hexfloat << x;
  }
  EXPECT_TRUE(same_bits(dm::sin(0.0), 0.0));
  EXPECT_TRUE(same_bits(dm::sin(-0.0), -0.0));
  EXPECT_EQ(dm::cos(0.0), 1.0);
  EXPECT_EQ(dm::cos(-0.0), 1.0);
  EXPECT_TRUE(same_bits(dm::sin(kMinSub), kMinSub));
  EXPECT_TRUE(same_bits(dm::sin(-1e-300), -1e-300));
  for (double bad : {kInf, -kInf, kNaN}) {
    EXPECT_TRUE(std::isnan(dm::sin(bad)));
    EXPECT_TRUE(std::isnan(dm::cos(bad)));
    double s = 0, c = 0;
    dm::sincos(bad, &s, &c);
    EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  }
}

// ---- atan, atan2 ---------------------------------------------------------------------------

TEST(DetMath, AtanMatchesLibmWithinOneUlp) {
  Rng r(3);
  expect1("atan [-1, 1]", 1, [&] { return r.uni(-1, 1); }, dm::atan, latan);
  expect1("atan [-20, 20]", 1, [&] { return r.uni(-20, 20); }, dm::atan, latan);
  expect1("atan |x| log-uniform, all finite", 1, [&] { return r.slogu(-1074, 1023); }, dm::atan, latan);
  expect1("atan |x| in [2^-8, 2^8]", 1, [&] { return r.slogu(-8, 7); }, dm::atan, latan);
  expect1("atan near k/16", 1, [&] { return r.integer(0, 32) / 16.0 + r.uni(-0x1p-30, 0x1p-30); }, dm::atan, latan);
}

TEST(DetMath, AtanSpecialValues) {
  EXPECT_TRUE(same_bits(dm::atan(0.0), 0.0));
  EXPECT_TRUE(same_bits(dm::atan(-0.0), -0.0));
  EXPECT_TRUE(same_bits(dm::atan(kMinSub), kMinSub));
  EXPECT_TRUE(same_bits(dm::atan(kInf), std::atan(kInf)));
  EXPECT_TRUE(same_bits(dm::atan(-kInf), std::atan(-kInf)));
  EXPECT_TRUE(same_bits(dm::atan(kMax), std::atan(kMax)));
  EXPECT_TRUE(same_bits(dm::atan(1.0), std::atan(1.0)));  // pi/4 rounded
  EXPECT_TRUE(std::isnan(dm::atan(kNaN)));
  Rng r(4);
  for (int i = 0; i < 10000; ++i) {
    double x = r.logu(-1074, 1023);
    ASSERT_TRUE(same_bits(dm::atan(-x), -dm::atan(x)));
  }
}

TEST(DetMath, Atan2MatchesLibmWithinOneUlp) {
  Rng r(5);
  auto check = [&](const char* what, std::function<In()> gen) {
    expect_max_ulps(
        what, 1, kN, gen, [](In in) { return dm::atan2(in.y, in.x); },
        [](In in) { return std::atan2(in.y, in.x); });
  };
  check("atan2 unit square, all quadrants", [&] { return In{r.uni(-1, 1), r.uni(-1, 1)}; });
  check("atan2 |x|,|y| in [2^-70, 2^70]",
        [&] { return In{r.slogu(-70, 69), r.slogu(-70, 69)}; });
  check("atan2 |x|,|y| log-uniform, all finite",
        [&] { return In{r.slogu(-1074, 1023), r.slogu(-1074, 1023)}; });
  check("atan2 |y/x| near 1", [&] {
    double x = r.slogu(-40, 40);
    double sy = r.sign();
    return In{x, sy * x * (1 + r.uni(-1e-3, 1e-3))};
  });
}

TEST(DetMath, Atan2QuadrantsAndSpecialValues) {
  const double pi = std::atan2(0.0, -1.0), pio2 = std::atan2(1.0, 0.0);
  EXPECT_TRUE(same_bits(dm::atan2(0.0, -0.0), pi));
  EXPECT_TRUE(same_bits(dm::atan2(-0.0, -0.0), -pi));
  EXPECT_TRUE(same_bits(dm::atan2(0.0, 0.0), 0.0));
  EXPECT_TRUE(same_bits(dm::atan2(-0.0, 0.0), -0.0));
  EXPECT_TRUE(same_bits(dm::atan2(0.0, -3.0), pi));
  EXPECT_TRUE(same_bits(dm::atan2(-0.0, -3.0), -pi));
  EXPECT_TRUE(same_bits(dm::atan2(2.0, 0.0), pio2));
  EXPECT_TRUE(same_bits(dm::atan2(-2.0, -0.0), -pio2));
  EXPECT_TRUE(same_bits(dm::atan2(1.0, 1.0), std::atan2(1.0, 1.0)));
  EXPECT_TRUE(same_bits(dm::atan2(1.0, -1.0), std::atan2(1.0, -1.0)));  // 3pi/4
  EXPECT_TRUE(same_bits(dm::atan2(-1.0, -1.0), std::atan2(-1.0, -1.0)));
  EXPECT_EQ(dm::pi, pi);
  // Every pair of special and extreme values: zeros and infinities exactly as C99 Annex F
  // (and glibc), including the sign of zero; finite pairs within 1 ulp.
  const double v[] = {0.0,  -0.0, kMinSub, -kMinSub, 1e-310, -1e-310, 1.0,   -1.0, 3.0,
                      -3.0, 1e300, -1e300, kMax,     -kMax,   kInf,    -kInf, kNaN};
  for (double y : v) {
    for (double x : v) {
      double a = dm::atan2(y, x), b = std::atan2(y, x);
      if (std::isnan(x) || std::isnan(y)) {
        EXPECT_TRUE(std::isnan(a));
      } else if (y == 0 || x == 0 || std::isinf(x) || std::isinf(y)) {
        EXPECT_TRUE(same_bits(a, b)) << std::hexfloat << "atan2(" << y << ", " << x << ") = " << a << ", libm " << b;
      } else {
        EXPECT_LE(ulp_diff(a, b), 1) << std::hexfloat << "atan2(" << y << ", " << x << ")";
        EXPECT_EQ(std::signbit(a), std::signbit(y));
      }
    }
  }
  // Quadrants: sign follows y, |angle| >= pi/2 when x < 0 and <= pi/2 when x > 0.
  Rng r(6);
  for (int i = 0; i < 20000; ++i) {
    double y = r.slogu(-30, 30), x = r.slogu(-30, 30);
    double a = dm::atan2(y, x);
    ASSERT_EQ(std::signbit(a), std::signbit(y));
    ASSERT_TRUE(x < 0 ? std::fabs(a) >= pio2 : std::fabs(a) <= pio2) << std::hexfloat << y << " " << x;
    ASSERT_TRUE(same_bits(dm::atan2(-y, x), -a));
  }
}

// ---- exp, log ------------------------------------------------------------------------------

TEST(DetMath, ExpMatchesLibmWithinOneUlp) {
  Rng r(7);
  expect1("exp [-1, 1]", 1, [&] { return r.uni(-1, 1); }, dm::exp, lexp);
  expect1("exp [-746, 710] (full range)", 1, [&] { return r.uni(-746, 710); }, dm::exp, lexp);
  expect1("exp [-745.2, -708] (subnormal results)", 1, [&] { return r.uni(-745.2, -708); }, dm::exp, lexp);
  expect1("exp [700, 709.8] (near overflow)", 1, [&] { return r.uni(700, 709.8); }, dm::exp, lexp);
  expect1("exp |x| < 2^-20", 1, [&] { return r.slogu(-1074, -21); }, dm::exp, lexp);
}

TEST(DetMath, ExpSpecialValues) {
  EXPECT_TRUE(same_bits(dm::exp(0.0), 1.0));
  EXPECT_TRUE(same_bits(dm::exp(-0.0), 1.0));
  EXPECT_EQ(dm::exp(1.0), std::exp(1.0));
  EXPECT_EQ(dm::exp(kInf), kInf);
  EXPECT_TRUE(same_bits(dm::exp(-kInf), 0.0));
  EXPECT_TRUE(std::isnan(dm::exp(kNaN)));
  EXPECT_EQ(dm::exp(709.78), std::exp(709.78));
  EXPECT_EQ(dm::exp(709.8), kInf);
  EXPECT_EQ(dm::exp(710.0), kInf);
  EXPECT_EQ(dm::exp(1e300), kInf);
  EXPECT_EQ(dm::exp(-745.1), kMinSub);
  EXPECT_TRUE(same_bits(dm::exp(-746.0), 0.0));
  EXPECT_TRUE(same_bits(dm::exp(-1e300), 0.0));
  EXPECT_LE(ulp_diff(dm::exp(0x1.62e42fefa39efp+9), std::exp(0x1.62e42fefa39efp+9)), 1);  // 1024 ln2 rounded
  EXPECT_LE(ulp_diff(dm::exp(-0x1.74385446d71c3p+9), std::exp(-0x1.74385446d71c3p+9)), 1);
}

TEST(DetMath, LogMatchesLibmWithinOneUlp) {
  Rng r(8);
  expect1("log all positive doubles (random bits)", 1,
          [&] { return std::bit_cast<double>(r.g() >> 1); }, dm::log, llog);
  expect1("log subnormals", 1, [&] { return std::bit_cast<double>(r.g() >> 12); }, dm::log, llog);
  expect1("log [0.5, 2]", 1, [&] { return r.uni(0.5, 2); }, dm::log, llog);
  expect1("log 1 +- 2^-20", 1, [&] { return 1 + r.uni(-0x1p-20, 0x1p-20); }, dm::log, llog);
  expect1("log log-uniform, all finite", 1, [&] { return r.logu(-1074, 1023); }, dm::log, llog);
}

TEST(DetMath, LogSpecialValuesAndIdentities) {
  EXPECT_TRUE(same_bits(dm::log(1.0), 0.0));
  EXPECT_EQ(dm::log(0.0), -kInf);
  EXPECT_EQ(dm::log(-0.0), -kInf);
  EXPECT_EQ(dm::log(kInf), kInf);
  EXPECT_TRUE(std::isnan(dm::log(-1.0)));
  EXPECT_TRUE(std::isnan(dm::log(-kMinSub)));
  EXPECT_TRUE(std::isnan(dm::log(-kInf)));
  EXPECT_TRUE(std::isnan(dm::log(kNaN)));
  EXPECT_EQ(dm::log(2.0), std::log(2.0));
  EXPECT_LE(ulp_diff(dm::log(kMinSub), std::log(kMinSub)), 1);
  EXPECT_LE(ulp_diff(dm::log(kMax), std::log(kMax)), 1);
  EXPECT_LE(ulp_diff(dm::log(std::nextafter(1.0, 0.0)), std::log(std::nextafter(1.0, 0.0))), 1);
  EXPECT_LE(ulp_diff(dm::log(std::nextafter(1.0, 2.0)), std::log(std::nextafter(1.0, 2.0))), 1);
  Rng r(9);
  for (int i = 0; i < kN; ++i) {
    double x = r.logu(-1000, 1000);
    // exp(log x) = x up to log's rounding amplified by |log x| (relative 2^-53 |log x|).
    double back = dm::exp(dm::log(x));
    ASSERT_LE(std::fabs(back - x), x * 0x1p-52 * (2 + std::fabs(std::log(x)))) << std::hexfloat << x;
    double t = r.uni(-700, 700);  // log(exp t) = t to ~1 ulp of exp, i.e. 2^-52 absolute
    ASSERT_NEAR(dm::log(dm::exp(t)), t, 0x1p-52 + std::fabs(t) * 0x1p-52) << std::hexfloat << t;
  }
}

// ---- pow -----------------------------------------------------------------------------------

TEST(DetMath, PowFastPathsAreExactExpressions) {
  Rng r(10);
  for (int i = 0; i < kN; ++i) {
    double x = i % 2 ? r.uni(0, 10) : r.logu(-1074, 1023);
    ASSERT_TRUE(same_bits(dm::pow(x, 0.0), 1.0));
    ASSERT_TRUE(same_bits(dm::pow(x, 1.0), x));
    ASSERT_TRUE(same_bits(dm::pow(x, 0.5), std::sqrt(x)));
    ASSERT_TRUE(same_bits(dm::pow(x, 1.5), x * std::sqrt(x))) << std::hexfloat << x;
    ASSERT_TRUE(same_bits(dm::pow(x, 2.0), x * x));
    ASSERT_TRUE(same_bits(dm::pow(x, 2.5), x * x * std::sqrt(x)));
    ASSERT_TRUE(same_bits(dm::pow(x, 3.0), x * x * x));
    ASSERT_TRUE(same_bits(dm::pow(x, 4.0), (x * x) * (x * x)));
    ASSERT_TRUE(same_bits(dm::pow(x, -1.0), 1 / x));
    ASSERT_TRUE(same_bits(dm::pow(x, -2.0), 1 / (x * x)));
  }
  // Their accuracy is that of the expressions: up to ~1.3 ulp for 1.5 and 3, ~1.9 for 2.5
  // and 4, so within 2 of libm.
  for (double y : {1.5, 2.5, 3.0, 4.0, -2.0}) {
    expect_max_ulps(
        "pow fast path y = " + std::to_string(y), 2, kN / 4, [&] { return In{r.uni(0, 100), y}; },
        [](In in) { return dm::pow(in.x, in.y); }, [](In in) { return std::pow(in.x, in.y); });
  }
}

TEST(DetMath, PowIntegersAreCorrectlyRoundedAndExact) {
  for (int k = 0; k <= 22; ++k) {  // 10^k is a double for k <= 22
    double p = 1;
    for (int i = 0; i < k; ++i) p *= 10;
    EXPECT_EQ(dm::pow(10.0, k), p) << k;
  }
  for (int k = -1074; k <= 1023; ++k) EXPECT_EQ(dm::pow(2.0, k), std::ldexp(1.0, k)) << k;
  EXPECT_EQ(dm::pow(3.0, 33.0), 5559060566555523.0);
  EXPECT_EQ(dm::pow(-3.0, 33.0), -5559060566555523.0);
  EXPECT_EQ(dm::pow(0.5, -7.0), 128.0);
  EXPECT_EQ(dm::pow(2.0, 1024.0), kInf);
  EXPECT_EQ(dm::pow(2.0, -1075.0), 0.0);
  Rng r(11);
  expect_max_ulps(
      "pow integer y in [-40, 40] (not fast paths)", 1, kN,
      [&] {
        int n;
        do n = r.integer(-40, 40);
        while (n >= -2 && n <= 4);
        return In{r.uni(0.5, 2), static_cast<double>(n)};
      },
      [](In in) { return dm::pow(in.x, in.y); }, [](In in) { return std::pow(in.x, in.y); });
  expect_max_ulps(
      "pow integer |y| < 2^20, x near 1", 1, kN,
      [&] { return In{1 + r.uni(-1e-5, 1e-5), static_cast<double>(r.integer(-(1 << 20), 1 << 20))}; },
      [](In in) { return dm::pow(in.x, in.y); }, [](In in) { return std::pow(in.x, in.y); });
}

TEST(DetMath, PowGeneralPathMatchesLibm) {
  // exp(y log x) with log x and the product in double-double: measured within 1 ulp of
  // libm (true error ~0.53 ulp); up to 2 would still be acceptable per MODEL.md §9.
  Rng r(12);
  auto check = [&](const char* what, std::function<In()> gen) {
    expect_max_ulps(
        what, 1, kN, gen, [](In in) { return dm::pow(in.x, in.y); },
        [](In in) { return std::pow(in.x, in.y); });
  };
  check("pow x in [2^-30, 2^30], y in [-20, 20]", [&] { return In{r.logu(-30, 29), r.uni(-20, 20)}; });
  check("pow x in [0, 10], y in [0, 3]", [&] { return In{r.uni(0, 10), r.uni(0, 3)}; });
  check("pow x all finite, |y| < 1", [&] { return In{r.logu(-1074, 1023), r.uni(-1, 1)}; });
  check("pow x near 1, |y| < 1e6", [&] { return In{1 + r.uni(-1e-3, 1e-3), r.uni(-1e6, 1e6)}; });
  check("pow results near overflow/underflow", [&] { return In{r.uni(1.5, 3), r.uni(-1600, 1600)}; });
}

TEST(DetMath, PowSpecialValues) {
  EXPECT_EQ(dm::pow(kNaN, 0.0), 1.0);
  EXPECT_EQ(dm::pow(1.0, kNaN), 1.0);
  EXPECT_EQ(dm::pow(1.0, kInf), 1.0);
  EXPECT_EQ(dm::pow(-1.0, kInf), 1.0);
  EXPECT_TRUE(std::isnan(dm::pow(kNaN, 0.7)));
  EXPECT_TRUE(std::isnan(dm::pow(2.0, kNaN)));
  EXPECT_TRUE(same_bits(dm::pow(0.0, 2.7), 0.0));
  EXPECT_EQ(dm::pow(0.0, -2.7), kInf);
  EXPECT_EQ(dm::pow(kInf, 0.3), kInf);
  EXPECT_TRUE(same_bits(dm::pow(kInf, -0.3), 0.0));
  EXPECT_TRUE(same_bits(dm::pow(0.5, kInf), 0.0));
  EXPECT_EQ(dm::pow(0.5, -kInf), kInf);
  EXPECT_EQ(dm::pow(2.0, kInf), kInf);
  EXPECT_TRUE(same_bits(dm::pow(2.0, -kInf), 0.0));
  EXPECT_EQ(dm::pow(2.0, 1e10), kInf);
  EXPECT_TRUE(same_bits(dm::pow(2.0, -1e10), 0.0));
  EXPECT_TRUE(std::isnan(dm::pow(-2.0, 0.5)));
  EXPECT_TRUE(std::isnan(dm::pow(-8.0, 1.0 / 3)));
  EXPECT_EQ(dm::pow(-2.0, 3.0), -8.0);
  EXPECT_EQ(dm::pow(-2.0, 5.0), -32.0);
  EXPECT_EQ(dm::pow(-2.0, 6.0), 64.0);
  EXPECT_EQ(dm::pow(-2.0, -5.0), -1.0 / 32);
}

// ---- reproducibility ---------------------------------------------------------------------

TEST(DetMath, GoldenBits) {
  // FNV-1a over the bits of every function on fixed inputs. The point of dm is that this is
  // the same on every x86-64 machine (and compiler flags as in CMakeLists.txt); if it
  // changes, either dm was changed on purpose (update the constant) or a build lost its
  // determinism (e.g. FMA contraction), which is exactly what MODEL.md §9 forbids.
  Rng r(13);
  std::uint64_t h = 0xcbf29ce484222325u;
  auto mix = [&](double v) {
    std::uint64_t b = std::bit_cast<std::uint64_t>(v);
    for (int i = 0; i < 8; ++i) h = (h ^ ((b >> (8 * i)) & 0xff)) * 0x100000001b3u;
  };
  for (int i = 0; i < 20000; ++i) {
    double a = r.uni(-1e3, 1e3), b = r.slogu(-1074, 1023), c = r.uni(0, 50);
    double s, co;
    dm::sincos(a, &s, &co);
    mix(s), mix(co), mix(dm::sin(b)), mix(dm::cos(b));
    mix(dm::atan(b)), mix(dm::atan2(a, b)), mix(dm::atan2(b, a));
    mix(dm::exp(a)), mix(dm::log(std::fabs(b))), mix(dm::pow(c, a / 100)), mix(dm::pow(c, 1.5));
  }
  std::printf("[ golden   ] 0x%016llx\n", static_cast<unsigned long long>(h));
  EXPECT_EQ(h, 0x5bff4857780818dfu);
}
