#include "engine/time_profile.h"

#include "engine/detmath.h"

namespace cyclo {

namespace {

// Linear from (t0, v0) to (t1, v1), t in [t0, t1]: the value, its slope, and its integral
// from t0.
ProfileValue segment(double t0, double v0, double t1, double v1, double t) {
  const double slope = (v1 - v0) / (t1 - t0), s = t - t0;
  return {v0 * s + 0.5 * slope * s * s, v0 + slope * s, slope};
}

// Piecewise linear through (t[i], v[i]), constant outside (a ramp is two points). At a
// point the rate is the next segment's: a run that starts at t[0] = 0 gets its slope.
ProfileValue piecewise_linear(const std::vector<double>& t, const std::vector<double>& v,
                              double x) {
  if (x < t[0]) return {v[0] * x, v[0], 0.0};
  double integral = v[0] * t[0];
  const size_t n = t.size();
  for (size_t i = 0; i + 1 < n; ++i) {
    if (x < t[i + 1]) {
      ProfileValue p = segment(t[i], v[i], t[i + 1], v[i + 1], x);
      p.integral += integral;
      return p;
    }
    integral += 0.5 * (v[i] + v[i + 1]) * (t[i + 1] - t[i]);
  }
  return {integral + v[n - 1] * (x - t[n - 1]), v[n - 1], 0.0};
}

// v[0], then each change i from v[i] to v[i + 1] by Adams' cubic STEP over
// [t[i], t[i] + tau]: 3s^2 - 2s^3, whose integral is tau (s^3 - s^4/2).
ProfileValue steps(const std::vector<double>& t, const std::vector<double>& v, double tau,
                   double x) {
  double integral = 0.0, last = 0.0;  // integral up to `last`, where the value is v[i]
  for (size_t i = 0; i < t.size(); ++i) {
    const double start = t[i], dv = v[i + 1] - v[i];
    if (x < start) break;
    integral += v[i] * (start - last);
    if (tau > 0.0 && x < start + tau) {
      const double s = (x - start) / tau;
      return {integral + v[i] * (x - start) + dv * tau * s * s * s * (1.0 - 0.5 * s),
              v[i] + dv * s * s * (3.0 - 2.0 * s), dv / tau * 6.0 * s * (1.0 - s)};
    }
    integral += v[i] * tau + 0.5 * dv * tau;  // the whole transition
    last = start + tau;
    if (i + 1 == t.size() || x < t[i + 1]) return {integral + v[i + 1] * (x - last), v[i + 1], 0.0};
  }
  return {integral + v[0] * (x - last), v[0], 0.0};  // before the first change
}

}  // namespace

ProfileValue evaluate(const TimeProfile& p, double t) {
  using Shape = TimeProfile::Shape;
  switch (p.shape) {
    case Shape::constant:
      return {p.value * t, p.value, 0.0};
    case Shape::ramp:
    case Shape::table:
      return piecewise_linear(p.t, p.v, t);
    case Shape::sine: {
      const double w = 2.0 * dm::pi * p.frequency;
      double s, c, s0, c0;
      dm::sincos(w * t + p.phase, &s, &c);
      dm::sincos(p.phase, &s0, &c0);
      return {p.mean * t + p.amplitude / w * (c0 - c), p.mean + p.amplitude * s,
              p.amplitude * w * c};
    }
    case Shape::steps:
      return steps(p.t, p.v, p.transition, t);
  }
  return {};
}

}  // namespace cyclo
