// Deterministic elementary functions (MODEL.md §9): see engine/detmath.h.
//
// Design note
// -----------
// Every function is built from +, -, *, /, sqrt, fabs, frexp, ldexp (all exactly rounded or
// exact on every IEEE-754 machine), comparisons and integer operations, so the same inputs
// give the same bits everywhere. This relies on the build's -ffp-contract=off: a fused
// multiply-add would break two_prod below (tests/test_detmath.cpp fails then, GoldenBits
// first). The recipe is the same throughout:
//   1. exact or double-double range reduction to a small interval,
//   2. a truncated Taylor series there, evaluated by Horner's rule, with the leading term(s)
//      kept exact with the error-free transformations two_sum / two_prod (Dekker/Veltkamp
//      splitting, no FMA),
//   3. one final rounding of hi + lo, so the result is faithful (error < 1 ulp) and hence
//      never more than 1 ulp from glibc's (which is within ~0.5 ulp of the truth).
// Ranges and true errors (against long double and Python decimal references; vs glibc the
// tests assert <= 1 ulp, and measure it, on 200k points per range):
//   sin, cos, sincos  all finite x, < 0.62 ulp. |x| < 2^20: Cody-Waite with pi/2 in four
//                     parts (three of 33 bits, so k*part is exact for k < 2^20). Beyond:
//                     Payne-Hanek with 64-bit integer arithmetic on 1216 bits of 2/pi, exact
//                     even for the double nearest a multiple of pi/2 (where glibc 2.36's cos
//                     is 8 ulp off). ~1.0-1.3x the time of std::sin + std::cos for sincos.
//   atan, atan2       all inputs, < 0.51 ulp; signed zeros, infinities and NaN as C99 Annex F.
//                     atan(u) = atan(k/16) + atan((u-k/16)/(1+u*k/16)) for |u| <= 1, quotient
//                     in double-double; |u| > 1 via pi/2 - atan(1/u).
//   exp               all doubles, < 0.53 ulp: x = (32m + j) ln2/32 + r, |r| <= ln2/64,
//                     exp(x) = 2^m 2^(j/32) exp(r); overflow -> inf; subnormal results are
//                     rounded a second time by ldexp (< 0.76 ulp there).
//   log               all positive doubles incl. subnormals, < 0.51 ulp: x = 2^e m with m in
//                     [0.75, 1.5), log m = log F + log1p((m - F)/F), F = 1 + j/128.
//   pow               fast paths exactly as the header lists them (error of the expression:
//                     up to 1.9 ulp); other integers |y| < 2^31 by double-double binary
//                     powering, < 0.51 ulp and exact when representable; otherwise
//                     exp(y log x) with log x and the product in double-double, < 0.76 ulp
//                     (< 0.54 for normal results).
// Constants (pi/2 parts, 2/pi bits, atan(k/16), 2^(j/32), log(1+j/128), ln 2) were computed
// with Python's decimal module at 200-500 digits; hi is the nearest double, lo the nearest
// double to the remainder. The generator is in the comment at the end of this file.
#include "engine/detmath.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace cyclo::dm {
namespace {

using u64 = std::uint64_t;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMax = std::numeric_limits<double>::max();

// ---- error-free transformations ---------------------------------------------------------

struct DD {  // unevaluated sum hi + lo
  double hi, lo;
};

// a + b = s.hi + s.lo exactly (Knuth).
inline DD two_sum(double a, double b) {
  double s = a + b;
  double bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}

// a + b = s.hi + s.lo exactly, given |a| >= |b| (Dekker).
inline DD fast_two_sum(double a, double b) {
  double s = a + b;
  return {s, b - (s - a)};
}

// a = hi + lo with hi holding the top 26 bits (Veltkamp); |a| < 2^995.
inline DD split(double a) {
  double c = 0x1.0000002p27 * a;  // 2^27 + 1
  double hi = c - (c - a);
  return {hi, a - hi};
}

// a * b = p.hi + p.lo exactly (Dekker), barring overflow/underflow.
inline DD two_prod(double a, double b) {
  double p = a * b;
  DD as = split(a), bs = split(b);
  return {p, ((as.hi * bs.hi - p) + as.hi * bs.lo + as.lo * bs.hi) + as.lo * bs.lo};
}

inline bool sign_bit(double x) { return (std::bit_cast<u64>(x) >> 63) != 0; }

// c[0] + c[1] z + ... + c[N-1] z^(N-1), Horner's rule (fixed evaluation order).
template <int N>
inline double horner(double z, const double (&c)[N]) {
  double p = c[N - 1];
  for (int i = N - 2; i >= 0; --i) p = p * z + c[i];
  return p;
}

// 1/n! rounded to double (n! itself is exact in a double for n <= 22).
constexpr double inv_fact(int n) {
  double f = 1;
  for (int i = 2; i <= n; ++i) f *= i;
  return 1 / f;
}

// ---- constants (Python decimal, see end of file) ----------------------------------------

constexpr DD kPio2 = {0x1.921fb54442d18p+0, 0x1.1a62633145c07p-54};  // pi/2
constexpr DD kPi = {0x1.921fb54442d18p+1, 0x1.1a62633145c07p-53};    // pi
constexpr double k3Pio4 = 0x1.2d97c7f3321d2p+1;                      // 3pi/4 rounded
constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
// pi/2 = kPio2Cw[0] + ... + kPio2Cw[3] to ~2^-157; the first three have <= 33 bits.
constexpr double kPio2Cw[4] = {0x1.921fb544p+0, 0x1.0b4611a6p-34, 0x1.3198a2ep-69,
                               0x1.b839a252049c1p-104};

// ---- sin / cos ---------------------------------------------------------------------------

// Bits of 2/pi after the binary point, 64 per word, preceded by one zero word so that the
// window below may start up to 63 bits before the point.
constexpr u64 kTwoOverPiBits[20] = {
    0,
    0xa2f9836e4e441529, 0xfc2757d1f534ddc0, 0xdb6295993c439041, 0xfe5163abdebbc561,
    0xb7246e3a424dd2e0, 0x06492eea09d1921c, 0xfe1deb1cb129a73e, 0xe88235f52ebb4484,
    0xe99c7026b45f7e41, 0x3991d639835339f4, 0x9c845f8bbdf9283b, 0x1ff897ffde05980f,
    0xef2f118b5a0a6d1f, 0x6d367ecf27cb09b7, 0x4f463f669e5fea2d, 0x7527bac7ebe5f17b,
    0x3d0739f78a5292ea, 0x6bfb5fb11f8d5d08, 0x56033046fc7b6bab};

// Full 64 x 64 -> 128-bit product from 32-bit halves.
inline void mul64(u64 a, u64 b, u64& hi, u64& lo) {
  constexpr u64 m32 = 0xffffffffu;
  u64 p00 = (a & m32) * (b & m32), p01 = (a & m32) * (b >> 32);
  u64 p10 = (a >> 32) * (b & m32), p11 = (a >> 32) * (b >> 32);
  u64 mid = (p00 >> 32) + (p01 & m32) + (p10 & m32);
  lo = (mid << 32) | (p00 & m32);
  hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

// Cody-Waite for pi/4 < x < 2^20: k*part is exact for the three 33-bit parts, the tail
// part is rounded at ~2^-137, and the subtractions are tracked in double-double.
int reduce_cody_waite(double x, DD& r) {
  int k = static_cast<int>(x * kTwoOverPi + 0.5);
  double dk = k;
  double a = x - dk * kPio2Cw[0];  // exact (Sterbenz)
  DD s = two_sum(a, -(dk * kPio2Cw[1]));
  DD t = two_sum(s.hi, -(dk * kPio2Cw[2]));
  r = two_sum(t.hi, (s.lo + t.lo) - dk * kPio2Cw[3]);
  return k & 3;
}

// Payne-Hanek for x >= 2^20 (any finite x >= 2^-10 works): x = m 2^e with integer m < 2^53;
// the bits of 2/pi worth >= 4 after multiplying by x are dropped, the next 192 give
// x*2/pi mod 4 exactly to ~2^-137, i.e. >= 76 correct bits even for the closest doubles
// to a multiple of pi/2 (|r| ~ 2^-61).
int reduce_payne_hanek(double x, DD& r) {
  int ex;
  double f = std::frexp(x, &ex);
  u64 m = static_cast<u64>(std::ldexp(f, 53));
  int pos = (ex - 53 - 1) + 63;  // window starts at bit j = e-1 of 2/pi
  int w = pos >> 6, b = pos & 63;
  auto word = [&](int i) {
    const u64* t = kTwoOverPiBits + w + i;
    return b == 0 ? t[0] : (t[0] << b) | (t[1] >> (64 - b));
  };
  // 256-bit product m * (W0 W1 W2); bits >= 190 are x*2/pi's integer part, below the point.
  u64 h0, l0, h1, l1, h2, l2;
  mul64(m, word(0), h0, l0);
  mul64(m, word(1), h1, l1);
  mul64(m, word(2), h2, l2);
  u64 c0 = l2, c1 = h2 + l1;
  u64 c2 = h1 + l0 + (c1 < l1 ? 1 : 0);  // bits 128..191; higher bits are multiples of 4
  int q = static_cast<int>(c2 >> 62);
  constexpr u64 mask62 = (u64{1} << 62) - 1;
  u64 a2 = c2 & mask62, a1 = c1, a0 = c0;  // fraction = (a2 a1 a0) / 2^190
  bool neg = (a2 >> 61) != 0;              // fraction >= 1/2: use fraction - 1, q + 1
  if (neg) {
    ++q;
    a0 = ~a0 + 1;
    a1 = ~a1 + (a0 == 0 ? 1 : 0);
    a2 = (~a2 + (a0 == 0 && a1 == 0 ? 1 : 0)) & mask62;
  }
  int shift = 0;  // normalise so that bit 63 of a2 is set
  while (a2 == 0 && shift < 128) {
    a2 = a1, a1 = a0, a0 = 0, shift += 64;
  }
  int lz = std::countl_zero(a2);
  if (lz > 0 && lz < 64) {
    a2 = (a2 << lz) | (a1 >> (64 - lz));
    a1 = (a1 << lz) | (a0 >> (64 - lz));
    shift += lz;
  }
  // |fraction| = fh + fl, 106 bits, exact conversions.
  double fh = std::ldexp(static_cast<double>(a2 >> 11), -51 - shift);
  double fl = std::ldexp(static_cast<double>(((a2 & 0x7ff) << 42) | (a1 >> 22)), -104 - shift);
  DD p = two_prod(fh, kPio2.hi);
  p = fast_two_sum(p.hi, p.lo + (fh * kPio2.lo + fl * kPio2.hi));
  r = neg ? DD{-p.hi, -p.lo} : p;
  return q & 3;
}

// x = q pi/2 + r.hi + r.lo with |r| <= ~pi/4, for finite x >= 0; returns q mod 4.
int reduce_pio2(double x, DD& r) {
  if (x <= 0.5 * kPio2.hi) {
    r = {x, 0};
    return 0;
  }
  return x < 0x1p20 ? reduce_cody_waite(x, r) : reduce_payne_hanek(x, r);
}

// sin(r) for r = rh + rl, |r| <= ~pi/4, z = rh^2 exactly. r - r^3/6 exact up to one
// rounding; Taylor to r^17 (truncation < 2^-63 relative).
double sin_kernel(double rh, double rl, DD z) {
  static constexpr double c[] = {inv_fact(5),   -inv_fact(7),  inv_fact(9), -inv_fact(11),
                                 inv_fact(13), -inv_fact(15), inv_fact(17)};
  DD r3 = two_prod(rh, z.hi);  // rh^3 = r3.hi + r3.lo + rh z.lo
  double big = -(r3.hi / 6);
  double tail = -((r3.lo + rh * z.lo) / 6) + rh * z.hi * z.hi * horner(z.hi, c) +
                rl * (1 - 0.5 * z.hi);
  return rh + (big + tail);
}

// cos(r) likewise: 1 - r^2/2 exact as w + we; Taylor to r^18 (truncation < 2^-67).
double cos_kernel(double rh, double rl, DD z) {
  static constexpr double c[] = {inv_fact(4),   -inv_fact(6),  inv_fact(8),   -inv_fact(10),
                                 inv_fact(12), -inv_fact(14), inv_fact(16), -inv_fact(18)};
  double hz = 0.5 * z.hi;
  double w = 1 - hz;
  double we = (1 - w) - hz;  // exact: hz <= 0.31
  return w + ((we - 0.5 * z.lo) + (z.hi * z.hi * horner(z.hi, c) - rl * rh));
}

// ---- atan ---------------------------------------------------------------------------------

constexpr DD kAtanK16[17] = {  // atan(k/16)
    {0x0.0p+0, 0x0.0p+0},
    {0x1.ff55bb72cfdeap-5, -0x1.c934d86d23f1dp-60},
    {0x1.fd5ba9aac2f6ep-4, -0x1.cd37686760c17p-59},
    {0x1.7b97b4bce5b02p-3, 0x1.347b0b4f881cap-58},
    {0x1.f5b75f92c80ddp-3, 0x1.8ab6e3cf7afbdp-57},
    {0x1.362773707ebccp-2, -0x1.963a544b672d8p-57},
    {0x1.6f61941e4def1p-2, -0x1.c63aae6f6e918p-56},
    {0x1.a64eec3cc23fdp-2, -0x1.24dec1b50b7ffp-56},
    {0x1.dac670561bb4fp-2, 0x1.a2b7f222f65e2p-56},
    {0x1.0657e94db30d0p-1, -0x1.d5b495f6349e6p-56},
    {0x1.1e00babdefeb4p-1, -0x1.928df287a668fp-58},
    {0x1.345f01cce37bbp-1, 0x1.1021137c71102p-55},
    {0x1.4978fa3269ee1p-1, 0x1.2419a87f2a458p-56},
    {0x1.5d58987169b18p-1, 0x1.0028e4bc5e7cap-57},
    {0x1.700a7c5784634p-1, -0x1.8c34d25aadef6p-56},
    {0x1.819d0b7158a4dp-1, -0x1.bf76229d3b917p-56},
    {0x1.921fb54442d18p-1, 0x1.1a62633145c07p-55},
};

// atan(u) for u = uh + ul in [0, ~1], as unnormalised hi + lo (~2^-64 relative):
// atan(u) = atan(c) + atan(t), c = k/16 nearest u, t = (u-c)/(1+uc) in double-double,
// |t| <= 1/32, Taylor to t^13.
DD atan_kernel(double uh, double ul) {
  static constexpr double c[] = {-1.0 / 3, 1.0 / 5, -1.0 / 7, 1.0 / 9, -1.0 / 11, 1.0 / 13};
  int k = static_cast<int>(uh * 16 + 0.5);
  double th = uh, tl = ul;
  if (k > 0) {
    double ck = k * 0.0625;
    DD n = two_sum(uh, -ck);
    DD p = two_prod(uh, ck);
    DD d = fast_two_sum(1, p.hi);
    double dl = d.lo + p.lo + ul * ck;
    th = n.hi / d.hi;
    DD q = two_prod(th, d.hi);
    tl = (((n.hi - q.hi) - q.lo) + (n.lo + ul) - th * dl) / d.hi;
  }
  double z = th * th;
  double tail = (tl - tl * z) + th * z * horner(z, c);
  DD s = two_sum(kAtanK16[k].hi, th);
  return {s.hi, s.lo + (kAtanK16[k].lo + tail)};
}

// b.hi + b.lo - a.hi - a.lo as an unnormalised pair (for pi/2 - atan, pi - atan).
inline DD dd_sub(DD b, DD a) {
  DD s = two_sum(b.hi, -a.hi);
  return {s.hi, s.lo + (b.lo - a.lo)};
}

// 1/x as double-double (|x| in [2^-60, 2^60]).
inline DD dd_recip(double x) {
  double q = 1 / x;
  DD p = two_prod(q, x);
  return {q, ((1 - p.hi) - p.lo) / x};
}

// y/x as double-double for y, x in [2^-61, 2^61].
inline DD dd_div(double y, double x) {
  double q = y / x;
  DD p = two_prod(q, x);
  return {q, ((y - p.hi) - p.lo) / x};
}

// ---- exp / log ------------------------------------------------------------------------------

constexpr DD kExp2J32[32] = {  // 2^(j/32)
    {0x1.0000000000000p+0, 0x0.0p+0},
    {0x1.059b0d3158574p+0, 0x1.d73e2a475b465p-55},
    {0x1.0b5586cf9890fp+0, 0x1.8a62e4adc610bp-54},
    {0x1.11301d0125b51p+0, -0x1.6c51039449b3ap-54},
    {0x1.172b83c7d517bp+0, -0x1.19041b9d78a76p-55},
    {0x1.1d4873168b9aap+0, 0x1.e016e00a2643cp-54},
    {0x1.2387a6e756238p+0, 0x1.9b07eb6c70573p-54},
    {0x1.29e9df51fdee1p+0, 0x1.612e8afad1255p-55},
    {0x1.306fe0a31b715p+0, 0x1.6f46ad23182e4p-55},
    {0x1.371a7373aa9cbp+0, -0x1.63aeabf42eae2p-54},
    {0x1.3dea64c123422p+0, 0x1.ada0911f09ebcp-55},
    {0x1.44e086061892dp+0, 0x1.89b7a04ef80d0p-59},
    {0x1.4bfdad5362a27p+0, 0x1.d4397afec42e2p-56},
    {0x1.5342b569d4f82p+0, -0x1.07abe1db13cadp-55},
    {0x1.5ab07dd485429p+0, 0x1.6324c054647adp-54},
    {0x1.6247eb03a5585p+0, -0x1.383c17e40b497p-54},
    {0x1.6a09e667f3bcdp+0, -0x1.bdd3413b26456p-54},
    {0x1.71f75e8ec5f74p+0, -0x1.16e4786887a99p-55},
    {0x1.7a11473eb0187p+0, -0x1.41577ee04992fp-55},
    {0x1.82589994cce13p+0, -0x1.d4c1dd41532d8p-54},
    {0x1.8ace5422aa0dbp+0, 0x1.6e9f156864b27p-54},
    {0x1.93737b0cdc5e5p+0, -0x1.75fc781b57ebcp-57},
    {0x1.9c49182a3f090p+0, 0x1.c7c46b071f2bep-56},
    {0x1.a5503b23e255dp+0, -0x1.d2f6edb8d41e1p-54},
    {0x1.ae89f995ad3adp+0, 0x1.7a1cd345dcc81p-54},
    {0x1.b7f76f2fb5e47p+0, -0x1.5584f7e54ac3bp-56},
    {0x1.c199bdd85529cp+0, 0x1.11065895048ddp-55},
    {0x1.cb720dcef9069p+0, 0x1.503cbd1e949dbp-56},
    {0x1.d5818dcfba487p+0, 0x1.2ed02d75b3707p-55},
    {0x1.dfc97337b9b5fp+0, -0x1.1a5cd4f184b5cp-54},
    {0x1.ea4afa2a490dap+0, -0x1.e9c23179c2893p-54},
    {0x1.f50765b6e4540p+0, 0x1.9d3e12dd8a18bp-54},
};

constexpr DD kLog1pJ128[97] = {  // log(1 + j/128), j = -32 .. 64
    {-0x1.269621134db92p-2, -0x1.e0efadd9db02bp-56},  // -32
    {-0x1.1bf99635a6b95p-2, 0x1.12aeb84249223p-57},  // -31
    {-0x1.1178e8227e47cp-2, 0x1.0e63a5f01c691p-57},  // -30
    {-0x1.07138604d5862p-2, -0x1.cdb16ed4e9138p-56},  // -29
    {-0x1.f991c6cb3b379p-3, -0x1.f665066f980a2p-57},  // -28
    {-0x1.e530effe71012p-3, -0x1.2276041f43042p-59},  // -27
    {-0x1.d1037f2655e7bp-3, -0x1.60629242471a2p-57},  // -26
    {-0x1.bd087383bd8adp-3, -0x1.dd355f6a516d7p-60},  // -25
    {-0x1.a93ed3c8ad9e3p-3, -0x1.bcafa9de97203p-57},  // -24
    {-0x1.95a5adcf7017fp-3, -0x1.142c507fb7a3dp-58},  // -23
    {-0x1.823c16551a3c2p-3, 0x1.1232ce70be781p-57},  // -22
    {-0x1.6f0128b756abcp-3, 0x1.8de59c21e166cp-57},  // -21
    {-0x1.5bf406b543db2p-3, 0x1.1f5b44c0df7e7p-61},  // -20
    {-0x1.4913d8333b561p-3, 0x1.0d5604930f135p-58},  // -19
    {-0x1.365fcb0159016p-3, -0x1.7d411a5b944adp-58},  // -18
    {-0x1.23d712a49c202p-3, 0x1.6e38161051d69p-57},  // -17
    {-0x1.1178e8227e47cp-3, 0x1.0e63a5f01c691p-58},  // -16
    {-0x1.fe89139dbd566p-4, 0x1.ac9f4215f9393p-58},  // -15
    {-0x1.da727638446a2p-4, -0x1.401fa71733019p-58},  // -14
    {-0x1.b6ac88dad5b1cp-4, 0x1.0057eed1ca59fp-59},  // -13
    {-0x1.9335e5d594989p-4, 0x1.478a85704ccb7p-58},  // -12
    {-0x1.700d30aeac0e1p-4, 0x1.72566212cdd05p-61},  // -11
    {-0x1.4d3115d207eacp-4, -0x1.769f42c7842ccp-58},  // -10
    {-0x1.2aa04a44717a5p-4, 0x1.d15d38d2fa3f7p-58},  // -9
    {-0x1.08598b59e3a07p-4, 0x1.dd7009902bf32p-58},  // -8
    {-0x1.ccb73cdddb2ccp-5, 0x1.e48fb0500efd4p-59},  // -7
    {-0x1.894aa149fb343p-5, -0x1.a8be97660a23dp-60},  // -6
    {-0x1.466aed42de3eap-5, 0x1.cdd6f7f4a137ep-59},  // -5
    {-0x1.0415d89e74444p-5, -0x1.c05cf1d753622p-59},  // -4
    {-0x1.8492528c8cabfp-6, 0x1.d192d0619fa67p-60},  // -3
    {-0x1.0205658935847p-6, -0x1.27c8e8416e71fp-60},  // -2
    {-0x1.010157588de71p-7, -0x1.46662d417ced0p-62},  // -1
    {0x0.0p+0, 0x0.0p+0},  // 0
    {0x1.fe02a6b106789p-8, -0x1.e44b7e3711ebfp-67},  // 1
    {0x1.fc0a8b0fc03e4p-7, -0x1.83092c59642a1p-62},  // 2
    {0x1.7b91b07d5b11bp-6, -0x1.5b602ace3a510p-60},  // 3
    {0x1.f829b0e783300p-6, 0x1.33e3f04f1ef23p-60},  // 4
    {0x1.39e87b9febd60p-5, -0x1.5bfa937f551bbp-59},  // 5
    {0x1.77458f632dcfcp-5, 0x1.18d3ca87b9296p-59},  // 6
    {0x1.b42dd711971bfp-5, -0x1.eb9759c130499p-60},  // 7
    {0x1.f0a30c01162a6p-5, 0x1.85f325c5bbacdp-59},  // 8
    {0x1.16536eea37ae1p-4, -0x1.79da3e8c22cdap-60},  // 9
    {0x1.341d7961bd1d1p-4, -0x1.b599f227becbbp-58},  // 10
    {0x1.51b073f06183fp-4, 0x1.a49e39a1a8be4p-58},  // 11
    {0x1.6f0d28ae56b4cp-4, -0x1.906d99184b992p-58},  // 12
    {0x1.8c345d6319b21p-4, -0x1.4a697ab3424a9p-61},  // 13
    {0x1.a926d3a4ad563p-4, 0x1.942f48aa70ea9p-58},  // 14
    {0x1.c5e548f5bc743p-4, 0x1.5d617ef8161b1p-60},  // 15
    {0x1.e27076e2af2e6p-4, -0x1.61578001e0162p-60},  // 16
    {0x1.fec9131dbeabbp-4, -0x1.5746b9981b36cp-58},  // 17
    {0x1.0d77e7cd08e59p-3, 0x1.9a5dc5e9030acp-57},  // 18
    {0x1.1b72ad52f67a0p-3, 0x1.483023472cd74p-58},  // 19
    {0x1.29552f81ff523p-3, 0x1.301771c407dbfp-57},  // 20
    {0x1.371fc201e8f74p-3, 0x1.de6cb62af18a0p-58},  // 21
    {0x1.44d2b6ccb7d1ep-3, 0x1.9f4f6543e1f88p-57},  // 22
    {0x1.526e5e3a1b438p-3, -0x1.746ff8a470d3ap-57},  // 23
    {0x1.5ff3070a793d4p-3, -0x1.bc60efafc6f6ep-58},  // 24
    {0x1.6d60fe719d21dp-3, -0x1.caae268ecd179p-57},  // 25
    {0x1.7ab890210d909p-3, 0x1.be36b2d6a0608p-59},  // 26
    {0x1.87fa06520c911p-3, -0x1.bf7fdbfa08d9ap-57},  // 27
    {0x1.9525a9cf456b4p-3, 0x1.d904c1d4e2e26p-57},  // 28
    {0x1.a23bc1fe2b563p-3, 0x1.93711b07a998cp-59},  // 29
    {0x1.af3c94e80bff3p-3, -0x1.398cff3641985p-58},  // 30
    {0x1.bc286742d8cd6p-3, 0x1.4fce744870f55p-58},  // 31
    {0x1.c8ff7c79a9a22p-3, -0x1.4f689f8434012p-57},  // 32
    {0x1.d5c216b4fbb91p-3, 0x1.6e443597e4d40p-57},  // 33
    {0x1.e27076e2af2e6p-3, -0x1.61578001e0162p-59},  // 34
    {0x1.ef0adcbdc5936p-3, 0x1.48637950dc20dp-57},  // 35
    {0x1.fb9186d5e3e2bp-3, -0x1.caaae64f21acbp-57},  // 36
    {0x1.0402594b4d041p-2, -0x1.28ec217a5022dp-57},  // 37
    {0x1.0a324e27390e3p-2, 0x1.7dcfde8061c03p-56},  // 38
    {0x1.1058bf9ae4ad5p-2, 0x1.89fa0ab4cb31dp-58},  // 39
    {0x1.1675cababa60ep-2, 0x1.ce63eab883717p-61},  // 40
    {0x1.1c898c16999fbp-2, -0x1.0e5c62aff1c44p-60},  // 41
    {0x1.22941fbcf7966p-2, -0x1.76f5eb09628afp-56},  // 42
    {0x1.2895a13de86a3p-2, 0x1.7ad24c13f040ep-56},  // 43
    {0x1.2e8e2bae11d31p-2, -0x1.8f4cdb95ebdf9p-56},  // 44
    {0x1.347dd9a987d55p-2, -0x1.4dd4c580919f8p-57},  // 45
    {0x1.3a64c556945eap-2, -0x1.c68651945f97cp-57},  // 46
    {0x1.404308686a7e4p-2, -0x1.0bcfb6082ce6dp-56},  // 47
    {0x1.4618bc21c5ec2p-2, 0x1.f42decdeccf1dp-56},  // 48
    {0x1.4be5f957778a1p-2, -0x1.259b35b04813dp-57},  // 49
    {0x1.51aad872df82dp-2, 0x1.3927ac19f55e3p-59},  // 50
    {0x1.5767717455a6cp-2, 0x1.526adb283660cp-56},  // 51
    {0x1.5d1bdbf5809cap-2, 0x1.4236383dc7fe1p-56},  // 52
    {0x1.62c82f2b9c795p-2, 0x1.7b7af915300e5p-57},  // 53
    {0x1.686c81e9b14afp-2, -0x1.ddea0f7f58e3dp-57},  // 54
    {0x1.6e08eaa2ba1e4p-2, -0x1.cfb1b39ca3a0fp-56},  // 55
    {0x1.739d7f6bbd007p-2, -0x1.8c76ceb014b04p-56},  // 56
    {0x1.792a55fdd47a2p-2, 0x1.f057691fe9ed7p-56},  // 57
    {0x1.7eaf83b82afc3p-2, 0x1.92ce979ed2950p-56},  // 58
    {0x1.842d1da1e8b17p-2, 0x1.24ec519784676p-56},  // 59
    {0x1.89a3386c1425bp-2, -0x1.29639dfbbf0fbp-56},  // 60
    {0x1.8f11e873662c7p-2, 0x1.f85da755a61a3p-56},  // 61
    {0x1.947941c2116fbp-2, -0x1.16cc8bae0bbe4p-56},  // 62
    {0x1.99d958117e08bp-2, -0x1.a2b6889dc3e72p-57},  // 63
    {0x1.9f323ecbf984cp-2, -0x1.a92e513217f5cp-59},  // 64
};

constexpr double kInvLn2x32 = 0x1.71547652b82fep+5;   // 32/ln2
constexpr double kLn2d32Hi = 0x1.62e42feep-6;         // ln2/32, 32 bits: n*hi exact
constexpr double kLn2d32Lo = 0x1.a39ef35793c76p-38;
constexpr double kLn2Hi = 0x1.62e42fefa38p-1;         // ln2, 42 bits: e*hi exact
constexpr double kLn2Lo = 0x1.ef35793c76730p-45;

// exp(xh + xl), |xl| <= ~2^-50 |xh|. Table of 2^(j/32) and Taylor to r^7 on
// |r| <= ln2/64 (truncation < 2^-67); one rounding of 2^(j/32) (1 + p), then exact ldexp.
double exp_kernel(double xh, double xl) {
  static constexpr double c[] = {inv_fact(2), inv_fact(3), inv_fact(4),
                                 inv_fact(5), inv_fact(6), inv_fact(7)};
  if (xh != xh) return xh;
  if (xh > 710) return kInf;
  if (xh < -746) return 0;
  double t = xh * kInvLn2x32;
  int n = static_cast<int>(t < 0 ? t - 0.5 : t + 0.5);
  double dn = n;
  double r = ((xh - dn * kLn2d32Hi) - dn * kLn2d32Lo) + xl;  // first difference exact
  double p = r + r * r * horner(r, c);                       // exp(r) - 1
  const DD& T = kExp2J32[n & 31];
  double y = T.hi + (T.lo + (T.hi * p + T.lo * p));
  return std::ldexp(y, n >> 5);  // n = 32 (n >> 5) + (n & 31)
}

// log(x) = hi + lo (~2^-68 relative) for finite x > 0. log1p(u) = u - u^2/2 + u^3 (...)
// with u = (m - F)/F in double-double, |u| <= 2^-7.5, Taylor to u^9 (truncation < 2^-71).
DD log_kernel(double x) {
  static constexpr double c[] = {1.0 / 3, -1.0 / 4, 1.0 / 5, -1.0 / 6, 1.0 / 7, -1.0 / 8, 1.0 / 9};
  int e;
  double m = std::frexp(x, &e);
  if (m < 0.75) {  // m in [0.75, 1.5): no cancellation of e ln2 against log m
    m *= 2;
    e -= 1;
  }
  double d = (m - 1) * 128;      // exact
  int j = static_cast<int>(d < 0 ? d - 0.5 : d + 0.5);
  double F = 1 + j * 0x1p-7;
  double f = m - F;  // exact, |f| <= 2^-8
  double uh = f / F;
  DD p = two_prod(uh, F);
  double ul = ((f - p.hi) - p.lo) / F;
  DD u2 = two_prod(uh, uh);
  double tail = (ul - uh * ul) - 0.5 * u2.lo + uh * u2.hi * horner(uh, c);
  const DD& T = kLog1pJ128[j + 32];
  double de = e;
  DD a = two_sum(de * kLn2Hi, T.hi);
  DD b = two_sum(a.hi, uh);
  DD s = two_sum(b.hi, -0.5 * u2.hi);
  return fast_two_sum(s.hi, (a.lo + b.lo + s.lo) + ((de * kLn2Lo + T.lo) + tail));
}

// y is an odd integer (as a double).
bool is_odd_integer(double y) {
  if (!(std::fabs(y) < 0x1p53)) return false;  // also NaN, inf; larger doubles are even
  auto i = static_cast<std::int64_t>(y);
  return static_cast<double>(i) == y && (i & 1) != 0;
}

// y is a finite integer (as a double).
bool is_integer(double y) {
  if (!(std::fabs(y) < 0x1p53)) return std::fabs(y) <= kMax;  // all such doubles are
  return static_cast<double>(static_cast<std::int64_t>(y)) == y;
}

// (v.hi + v.lo) 2^e with v.hi in [0.5, 1): double-double with its own exponent, so that
// products of any size neither overflow nor leave the range where two_prod is exact.
struct DDE {
  DD v;
  std::int64_t e;
};

inline DDE dde_normalise(DD p, std::int64_t e) {
  int k;
  double h = std::frexp(p.hi, &k);
  return {{h, std::ldexp(p.lo, -k)}, e + k};
}

inline DDE dde_mul(DDE a, DDE b) {
  DD p = two_prod(a.v.hi, b.v.hi);
  p = fast_two_sum(p.hi, p.lo + (a.v.hi * b.v.lo + a.v.lo * b.v.hi));
  return dde_normalise(p, a.e + b.e);
}

// x^n for finite x > 0 and 0 < |n| < 2^31 by binary powering in double-double: relative
// error < |n| 2^-100 before the one final rounding, so x^n is exact whenever it is a double
// (10^k, 2^k, ...). Subnormal results are rounded twice (still faithful).
double pow_int(double x, std::int64_t n) {
  int ex;
  double m = std::frexp(x, &ex);
  DDE base{{m, 0}, ex}, acc{{0.5, 0}, 1};
  for (std::uint64_t k = n < 0 ? -n : n; k != 0; k >>= 1) {
    if (k & 1) acc = dde_mul(acc, base);
    if (k > 1) base = dde_mul(base, base);
  }
  if (n < 0) {  // 1 / (h + l) = q + ((1 - q h) - q l) / h
    double h = acc.v.hi, q = 1 / h;
    DD p = two_prod(q, h);
    acc = dde_normalise(fast_two_sum(q, (((1 - p.hi) - p.lo) - q * acc.v.lo) / h), -acc.e);
  }
  std::int64_t e = acc.e < -2200 ? -2200 : acc.e > 2200 ? 2200 : acc.e;
  return std::ldexp(acc.v.hi + acc.v.lo, static_cast<int>(e));
}

}  // namespace

// ---- public functions -------------------------------------------------------------------------

// sin(x) = +-sin(r) or +-cos(r) by quadrant; odd by construction (computed on |x|).
double sin(double x) {
  double ax = std::fabs(x);
  if (!(ax <= kMax)) return x - x;  // NaN, +-inf -> NaN
  DD r;
  int q = reduce_pio2(ax, r);
  DD z = two_prod(r.hi, r.hi);
  double s = (q & 1) ? cos_kernel(r.hi, r.lo, z) : sin_kernel(r.hi, r.lo, z);
  if (q & 2) s = -s;
  return sign_bit(x) ? -s : s;
}

// cos(x) = cos(|x|): +-cos(r) or -+sin(r) by quadrant.
double cos(double x) {
  double ax = std::fabs(x);
  if (!(ax <= kMax)) return x - x;
  DD r;
  int q = reduce_pio2(ax, r);
  DD z = two_prod(r.hi, r.hi);
  double c = (q & 1) ? sin_kernel(r.hi, r.lo, z) : cos_kernel(r.hi, r.lo, z);
  return ((q + 1) & 2) ? -c : c;
}

// Both with one reduction; bit-identical to sin(x), cos(x).
void sincos(double x, double* s, double* c) {
  double ax = std::fabs(x);
  if (!(ax <= kMax)) {
    *s = *c = x - x;
    return;
  }
  DD r;
  int q = reduce_pio2(ax, r);
  DD z = two_prod(r.hi, r.hi);
  double sr = sin_kernel(r.hi, r.lo, z), cr = cos_kernel(r.hi, r.lo, z);
  double sv = (q & 1) ? cr : sr, cv = (q & 1) ? sr : cr;
  if (q & 2) sv = -sv;
  if ((q + 1) & 2) cv = -cv;
  *s = sign_bit(x) ? -sv : sv;
  *c = cv;
}

// atan(x): kernel on |x| <= 1, pi/2 - atan(1/|x|) beyond, odd by construction.
double atan(double x) {
  double ax = std::fabs(x);
  if (ax != ax) return x + x;
  double r;
  if (ax <= 1) {
    DD a = atan_kernel(ax, 0);
    r = a.hi + a.lo;
  } else if (ax <= 0x1p60) {
    DD u = dd_recip(ax);
    DD a = dd_sub(kPio2, atan_kernel(u.hi, u.lo));
    r = a.hi + a.lo;
  } else {
    r = kPio2.hi;  // pi/2 - 1/x rounds to pi/2's double
  }
  return sign_bit(x) ? -r : r;
}

// atan2(y, x): C99 Annex F special cases, then atan of the smaller-over-larger ratio in
// double-double (after scaling both by the same power of two), mapped to the quadrant.
double atan2(double y, double x) {
  if (x != x || y != y) return x + y;
  bool sy = sign_bit(y), sx = sign_bit(x);
  double ay = std::fabs(y), ax = std::fabs(x);
  double r;
  if (ay == 0) {
    r = sx ? kPi.hi : 0;  // atan2(+-0, -0 or x < 0) = +-pi; (+-0, +0 or x > 0) = +-0
  } else if (ax == 0) {
    r = kPio2.hi;
  } else if (ay > kMax) {
    r = ax > kMax ? (sx ? k3Pio4 : 0.5 * kPio2.hi) : kPio2.hi;
  } else if (ax > kMax) {
    r = sx ? kPi.hi : 0;
  } else {
    int ey, ex;
    std::frexp(ay, &ey);
    std::frexp(ax, &ex);
    if (ey - ex > 60) {
      r = kPio2.hi;  // pi/2 -+ x/y with |x/y| < 2^-59 rounds to pi/2's double
    } else if (ex - ey > 60) {
      r = sx ? kPi.hi : ay / ax;  // atan(q) = q (1 - q^2/3), q < 2^-59
    } else {
      double ys = std::ldexp(ay, -ex), xs = std::ldexp(ax, -ex);  // exact
      DD a;
      if (ys <= xs) {
        DD u = dd_div(ys, xs);
        a = atan_kernel(u.hi, u.lo);
      } else {
        DD u = dd_div(xs, ys);
        a = dd_sub(kPio2, atan_kernel(u.hi, u.lo));
      }
      if (sx) a = dd_sub(kPi, fast_two_sum(a.hi, a.lo));
      r = a.hi + a.lo;
    }
  }
  return sy ? -r : r;
}

// exp(x) for every double; exp(0) == 1 exactly.
double exp(double x) { return exp_kernel(x, 0); }

// log(x): NaN below 0, -inf at +-0, inf at inf; log(1) == 0 exactly.
double log(double x) {
  if (x != x) return x + x;
  if (x < 0) return kNaN;
  if (x == 0) return -kInf;
  if (x > kMax) return x;
  return log_kernel(x).hi;
}

// x^y. Fast paths by basic operations and sqrt, bit-defined as written (delta^1.5 is
// delta * sqrt(delta)); their error is that of the operations, up to ~1.9 ulp for 2.5 and
// 4. Other integers |y| < 2^31: pow_int (~0.5 ulp, exact when representable); the rest:
// exp(y log|x|) with double-double log and product (~0.53 ulp). Negative x gives C99's
// value for integer y and NaN otherwise.
double pow(double x, double y) {
  if (y == 0) return 1;
  if (y == 1) return x;
  if (y == 0.5) return std::sqrt(x);
  if (y == 1.5) return x * std::sqrt(x);
  if (y == 2) return x * x;
  if (y == 2.5) return x * x * std::sqrt(x);
  if (y == 3) return x * x * x;
  if (y == 4) return (x * x) * (x * x);
  if (y == -1) return 1 / x;
  if (y == -2) return 1 / (x * x);
  if (x != x || y != y) return x == 1 ? 1 : x + y;  // C99: pow(1, NaN) = 1
  double ax = std::fabs(x);
  if (ax == 1 && !(std::fabs(y) <= kMax)) return 1;  // C99: pow(-1, +-inf) = 1
  if (y > kMax || y < -kMax) return (ax < 1) == (y > 0) ? 0 : kInf;
  if (sign_bit(x) && !is_integer(y) && ax != 0 && ax <= kMax) return kNaN;
  bool negate = sign_bit(x) && is_odd_integer(y);
  double r;
  if (ax == 1) {
    r = 1;
  } else if (ax == 0) {
    r = y > 0 ? 0 : kInf;
  } else if (ax > kMax) {
    r = y > 0 ? kInf : 0;
  } else if (std::fabs(y) < 0x1p31 && is_integer(y)) {
    r = pow_int(ax, static_cast<std::int64_t>(y));
  } else {
    DD l = log_kernel(ax);
    double th = y * l.hi;
    if (th > 2000) {
      r = kInf;
    } else if (th < -2000) {
      r = 0;
    } else {
      DD t = two_prod(y, l.hi);  // |y| <= 2000 / |log x| < 2^65: no overflow in split
      r = exp_kernel(t.hi, t.lo + y * l.lo);
    }
  }
  return negate ? -r : r;
}

}  // namespace cyclo::dm

// Generator of the constants above (python3, standard library only):
//
//   from decimal import Decimal as D, getcontext
//   getcontext().prec = 200
//   def pi():                # Machin: 16 atan(1/5) - 4 atan(1/239), fixed point 2^-1500
//       B = 1 << 1500
//       def acot(n):
//           s, t, k = 0, B // n, 1
//           while t:
//               s += t // k if k % 4 == 1 else -(t // k)
//               t //= n * n; k += 2
//           return s
//       return 16 * acot(5) - 4 * acot(239)
//   def atan(x):             # halve the argument 4 times, then Taylor
//       for _ in range(4): x = x / (1 + (1 + x * x).sqrt())
//       s, t, k = D(0), x, 1
//       while abs(t) > D(10) ** -190:
//           s += t / k if k % 4 == 1 else -t / k
//           t *= x * x; k += 2
//       return 16 * s
//   def hilo(v): hi = float(v); return hi, float(v - D(hi))    # float(Decimal) rounds right
//   def trunc_bits(v, bits):  # v > 0 truncated to `bits` significant bits
//       e = 0
//       while v >= 2: v /= 2; e += 1
//       while v < 1: v *= 2; e -= 1
//       return float(D(int(v * (1 << (bits - 1)))) / D(1 << (bits - 1)) * D(2) ** e)
//   P = pi(); PI = D(P) / D(2) ** 1500; ln2 = D(2).ln()
//   kPio2, kPi, k3Pio4, kTwoOverPi: hilo(PI / 2), hilo(PI), float(3 * PI / 4), float(2 / PI)
//   kPio2Cw: r = PI / 2; three times p = trunc_bits(r, 33), r -= D(p); then float(r)
//   kTwoOverPiBits (prec 500): N = int(D(2) * D(2) ** 1500 * D(2) ** 1216 / D(P)),
//       word i = (N >> (64 * (18 - i))) & (2**64 - 1), i = 0..18
//   kAtanK16[k] = hilo(atan(D(k) / 16)); kExp2J32[j] = hilo((ln2 * j / 32).exp())
//   kLog1pJ128[j + 32] = hilo((1 + D(j) / 128).ln()); kInvLn2x32 = float(32 / ln2)
//   kLn2d32Hi = trunc_bits(ln2 / 32, 32), kLn2d32Lo = float(ln2 / 32 - D(kLn2d32Hi))
//   kLn2Hi = trunc_bits(ln2, 42), kLn2Lo = float(ln2 - D(kLn2Hi))
