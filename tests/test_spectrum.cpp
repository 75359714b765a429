// The output-torque spectrum of the exact contact (MODEL.md §4, contact.search: exact): its
// lines are the gearbox's own, harmonics of the wheels' rotation relative to the input,
// f_in - f_out = 8.889 Hz (the sleeves' 133.3 Hz is 15 of them), and nothing stands at the
// point-passing frequencies of a discretized profile, where the discretized model has its
// largest lines. Series at every step (a decimated one aliases the point-passing lines);
// the ctest label is slow (a 4.25 s and a 1.25 s simulation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "engine/simulate.h"

namespace cyclo {
namespace {

constexpr double kStep = 1e-5;                             // solver.dt [s]
constexpr double kInput = 500.0 / 60.0;                    // f_in [Hz]
constexpr double kRelative = kInput * (1.0 + 1.0 / 15.0);  // f_in - f_out [Hz]

// torque_out (channel 6) at every step from t0 on.
struct Torque : SeriesSink {
  explicit Torque(double from) : t0(from) {}
  void columns(std::span<const std::string> names) override { ASSERT_EQ(names[6], "torque_out"); }
  void row(std::span<const double> v) override {
    if (v[0] >= t0 - 0.5 * kStep) values.push_back(v[6]);
  }
  double t0;
  std::vector<double> values;
};

std::vector<double> output_torque(Case c, double t_end) {
  c.solver.t_end = t_end;
  c.metrics.window = {0.25, t_end};
  Torque torque(0.25);
  RunControl control;
  control.every = 1;
  control.sink = &torque;
  const SimulationResult r = simulate(*build_model(c), control);
  EXPECT_EQ(r.termination, Termination::completed) << r.failure_reason;
  EXPECT_EQ(torque.values.size(), static_cast<size_t>(std::lround((t_end - 0.25) / kStep)) + 1);
  return torque.values;
}

// In-place radix-2 FFT, size a power of two.
void fft(std::vector<std::complex<double>>& a) {
  const size_t n = a.size();
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const std::complex<double> root = std::polar(1.0, -2.0 * M_PI / static_cast<double>(len));
    for (size_t i = 0; i < n; i += len) {
      std::complex<double> w = 1.0;
      for (size_t k = 0; k < len / 2; ++k) {
        if (k % 64 == 0) w = std::polar(1.0, -2.0 * M_PI * static_cast<double>(k) / len);
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v, a[i + k + len / 2] = u - v;
        w *= root;
      }
    }
  }
}

// Single-sided amplitude spectrum, mean removed, Hann window (a sinusoid of amplitude A
// shows A), zero-padded to at least 8 times the samples for a fine frequency grid.
struct Spectrum {
  explicit Spectrum(const std::vector<double>& y) {
    const size_t n = y.size();
    size_t size = 1;
    while (size < 8 * n) size <<= 1;
    double mean = 0.0;
    for (double v : y) mean += v;
    mean /= static_cast<double>(n);
    std::vector<std::complex<double>> a(size, 0.0);
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double w = 0.5 * (1.0 - std::cos(2.0 * M_PI * static_cast<double>(i) / (n - 1)));
      a[i] = w * (y[i] - mean);
      sum += w;
    }
    fft(a);
    df = 1.0 / (kStep * static_cast<double>(size));
    amplitude.resize(size / 2 + 1);
    for (size_t k = 0; k < amplitude.size(); ++k) amplitude[k] = 2.0 * std::abs(a[k]) / sum;
  }
  size_t bin(double f) const { return static_cast<size_t>(std::lround(f / df)); }
  double at(double f) const { return amplitude[bin(f)]; }
  double largest_near(double f, double half_width) const {
    return *std::max_element(amplitude.begin() + bin(f - half_width),
                             amplitude.begin() + bin(f + half_width) + 1);
  }
  double df = 0.0;                // [Hz]
  std::vector<double> amplitude;  // [N m]
};

struct Line {
  double frequency, amplitude;  // [Hz], [N m]
};

// The lines below f_max, largest first: local maxima that are the largest within +-4 Hz
// (wider than a line's main lobe and first side lobes, narrower than half the 8.9 Hz
// spacing of the mesh harmonics).
std::vector<Line> lines(const Spectrum& s, double f_max) {
  const size_t last = s.bin(f_max), reach = s.bin(4.0);
  std::vector<Line> out;
  for (size_t k = 1; k < last; ++k) {
    const double a = s.amplitude[k];
    if (a < s.amplitude[k - 1] || a < s.amplitude[k + 1]) continue;
    const size_t lo = k > reach ? k - reach : 0, hi = k + reach;
    if (*std::max_element(s.amplitude.begin() + lo, s.amplitude.begin() + hi + 1) > a) continue;
    out.push_back({s.df * static_cast<double>(k), a});
  }
  std::sort(out.begin(), out.end(),
            [](const Line& a, const Line& b) { return a.amplitude > b.amplitude; });
  return out;
}

// The noise floor near f: the rms amplitude over +-30 Hz away from the mesh harmonics,
// over sqrt(2): the scale of the Rayleigh distribution that the amplitude of noise has.
double noise_scale(const Spectrum& s, double f) {
  double sum = 0.0;
  long count = 0;
  for (size_t k = s.bin(f - 30.0); k <= s.bin(f + 30.0); ++k) {
    const double fk = s.df * static_cast<double>(k);
    if (std::abs(std::remainder(fk, kRelative)) < 3.0) continue;
    sum += s.amplitude[k] * s.amplitude[k];
    ++count;
  }
  return std::sqrt(sum / count / 2.0);
}

TEST(Spectrum, ExactContactHasOnlyTheGearboxLines) {
  Case exact;
  exact.contact.search = ContactSearch::exact;
  // 4 s after the ramp: the chaotic contacts leave a noise floor near the 1.6-1.7 kHz
  // resonance, Rayleigh-distributed in amplitude with a scale sigma that falls as
  // 1/sqrt(window): 2-3% of the largest line over 1 s, 1.4% over 4 s (noise_scale). The
  // bound of 5% at 1666.7 Hz is then missed by chance with probability
  // exp(-(5/1.4)^2/2) = 0.2% (over 1 s: 5-20%); at 555.6 Hz sigma is 0.1%.
  const Spectrum s(output_torque(exact, 4.25));
  const std::vector<Line> found = lines(s, 3000.0);
  ASSERT_GE(found.size(), 10u);
  const double largest = found[0].amplitude;
  for (size_t i = 0; i < 10; ++i) {
    SCOPED_TRACE(testing::Message() << "line " << i + 1 << " at " << found[i].frequency << " Hz, "
                                    << found[i].amplitude << " N m");
    EXPECT_NEAR(std::remainder(found[i].frequency, kRelative), 0.0, 0.5);
  }
  // The parametric point-passing frequencies N f_in / z_s of N = 1000 and 3000, which are
  // not multiples of f_in - f_out (62.5 and 187.5 of them).
  for (double f : {1000 * kInput / 15, 3000 * kInput / 15}) {
    SCOPED_TRACE(testing::Message() << f << " Hz, noise scale " << noise_scale(s, f) / largest
                                    << " of the largest line");
    EXPECT_LT(s.at(f), 0.05 * largest);
  }

  // The parametric model at N = 1000: its points pass a sleeve at 555.6 Hz; the 16 sleeves'
  // phases (2 pi N k / 16, N/16 = 62.5) cancel the odd harmonics, and the second and fourth
  // (1111.1, 2222.2 Hz) fall on multiples of f_in - f_out, where they are that model's
  // largest lines: 0.1 N m, about 15 times the exact model's largest, hundreds of times its
  // amplitude there. The exact contact has no such lines, wherever they fall.
  Case parametric;
  parametric.profile.discretization = Discretization::parametric;
  parametric.profile.curvature = CurvatureMethod::circle3;
  parametric.contact.damping = 200.0;
  parametric.profile.points = 1000;
  const Spectrum d(output_torque(parametric, 1.25));
  const std::vector<Line> discretized = lines(d, 3000.0);
  ASSERT_FALSE(discretized.empty());
  EXPECT_GT(discretized[0].amplitude, 10.0 * largest);
  for (double f : {2 * 1000 * kInput / 15, 4 * 1000 * kInput / 15}) {
    SCOPED_TRACE(testing::Message() << f << " Hz");
    EXPECT_NEAR(std::remainder(f, kRelative), 0.0, 1e-9);
    EXPECT_GT(d.largest_near(f, 0.5), 0.5 * discretized[0].amplitude);
    EXPECT_LT(s.largest_near(f, 0.5), 0.05 * d.largest_near(f, 0.5));
  }
}

}  // namespace
}  // namespace cyclo
