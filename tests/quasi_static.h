// The quasi-static Hertz load distribution of the paper's gearbox, independent of the
// engine (its own epitrochoid in std::complex, no cyclo code): what statics and Hertz's
// law say the contacts carry, the wheel turns by and the output winds up. Used by
// test_physics (the dynamic peaks) and test_static (the static analysis).
//
// A wheel carrying its share T_w of the load turns by a small angle a from its conjugate
// position (its centre is held by the cam); each external sleeve closes its gap g_k at the
// rate of its moment arm about the wheel centre, delta_k = a arm_k - g_k, and carries the
// Hertz force K_k delta_k^1.5; a follows from sum K_k delta_k^1.5 arm_k = T_w. The output
// turns on against the wheel by b - a, each pin pressing its hole by (b - a) R_o sin(alpha_j)
// (alpha_j its angle from the eccentric direction), with sum K (..)^1.5 R_o sin = T_w. The
// wind-up (the transmission error under load) is b. For the nominal gearbox the two wheels
// are each other turned by pi, so they carry equal shares.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

namespace cyclo::quasi {

// Paper Table 1 and MODEL.md §1, §4, §5.
constexpr double kLoad = 22.0;  // [N m]
constexpr double kLobes = 15.0, kSleeves = 16.0;
constexpr double kEccentricity = 0.0028, kShortWidth = 0.7, kSleeveRadius = 0.006;  // [m], -, [m]
constexpr double kPitchRadius = kEccentricity * kSleeves / kShortWidth;            // R_p [m]
constexpr double kPinCircle = 0.038, kPinSleeveRadius = 0.006;                     // [m]
constexpr double kHoleRadius = kPinSleeveRadius + kEccentricity;                   // r_h [m]
constexpr double kInputSpeed = 500.0 * 2.0 * M_PI / 60.0;                          // [rad/s]
constexpr double kWheelMass = 0.5998;                                              // [kg]
constexpr double kArcsec = 180.0 * 3600.0 / M_PI, kArcmin = 180.0 * 60.0 / M_PI;  // per rad
inline const double kEStar = 2.06e11 / (2 * (1 - 0.3 * 0.3));                      // [Pa]
inline double hertz(double effective_radius) {
  return 4.0 / 3.0 * kEStar * std::sqrt(effective_radius);
}
// Internal sleeve in its hole, constant curvature: R* = r_s r_h / (r_h - r_s).
inline const double kInternalStiffness =
    hertz(kPinSleeveRadius * kHoleRadius / (kHoleRadius - kPinSleeveRadius));
// The output's moment of inertia about the axis with its eight internal sleeves on the pins
// (their spin excluded: torque_out takes the forces at the sleeve centres) [kg m^2].
constexpr double kOutputInertia = 1.373e-4 + 8 * 0.048 * kPinCircle * kPinCircle;

using C = std::complex<double>;
inline const C i1(0.0, 1.0);

// The sleeve-centre epitrochoid R_p e^{it} + e e^{i z_k t} and its derivatives.
inline C curve(double t) {
  return kPitchRadius * std::exp(i1 * t) + kEccentricity * std::exp(i1 * kSleeves * t);
}
inline C d1(double t) {
  return i1 * (kPitchRadius * std::exp(i1 * t) + kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
}
inline C d2(double t) {
  return -(kPitchRadius * std::exp(i1 * t) +
           kSleeves * kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
}

// ---- external sleeves ------------------------------------------------------------------

struct SleeveContact {
  double arm = 0.0;        // [m] d delta / d(lag): > 0 where a lag of the wheel presses it
  double stiffness = 0.0;  // Hertz K [N/m^1.5]
};

// Wheel 1's external sleeves at its conjugate position for the cam angle phi: a sleeve
// centre sits on the epitrochoid in the wheel frame; the contact normal is the curve's, the
// wheel's radius there is the epitrochoid's minus q + dq (a profile offset by dq more).
inline std::vector<SleeveContact> conjugate_sleeves(double phi, double dq = 0.0) {
  const double theta = -(phi + M_PI) / kLobes;  // conjugate wheel angle
  const C centre = kEccentricity * std::exp(i1 * phi);
  std::vector<SleeveContact> out;
  for (int k = 0; k < 16; ++k) {
    const C s = (kPitchRadius * std::exp(i1 * (2 * M_PI * k / kSleeves)) - centre) * std::exp(-i1 * theta);
    // The curve parameter of the sleeve centre: nearest of a grid, then Newton on |.|^2.
    double t = 0.0, best = 1e9;
    for (int g = 0; g < 4000; ++g) {
      const double tg = 2 * M_PI * g / 4000;
      if (std::abs(curve(tg) - s) < best) best = std::abs(curve(tg) - s), t = tg;
    }
    for (int n = 0; n < 20; ++n) {
      const C r = curve(t) - s;
      t -= (std::conj(r) * d1(t)).real() / (std::norm(d1(t)) + (std::conj(r) * d2(t)).real());
    }
    const C tangent = d1(t) / std::abs(d1(t)), normal = -i1 * tangent;  // outward
    const C a = d1(t), b = d2(t);
    const double rho = std::pow(std::abs(a), 3) / (a.real() * b.imag() - a.imag() * b.real());
    const double wheel_radius = rho - kSleeveRadius - dq;
    out.push_back({(std::conj(s) * normal).imag(),
                   hertz(1.0 / (1.0 / wheel_radius + 1.0 / kSleeveRadius))});
  }
  return out;
}

struct Distribution {
  double rotation = 0.0;       // a [rad] beyond the closed gaps
  std::vector<double> force;   // (sleeves) [N]
  std::vector<double> penetration;  // (sleeves) [m]
  int contacts = 0;            // sleeves with delta > 0
  double largest_share = 0.0;  // largest force / their sum
};

// The lag a of a wheel carrying torque T_w > 0 on the contacts given, each with its gap at
// a = 0 (none: all closed), by bisection on the monotone moment balance.
inline Distribution distribute(const std::vector<SleeveContact>& c, double torque,
                               const std::vector<double>& gap = {}) {
  auto moment = [&](double a, Distribution* d) {
    double m = 0.0, total = 0.0, largest = 0.0;
    for (size_t k = 0; k < c.size(); ++k) {
      const double delta = a * c[k].arm - (gap.empty() ? 0.0 : gap[k]);
      const double f = delta > 0 ? c[k].stiffness * std::pow(delta, 1.5) : 0.0;
      m += f * c[k].arm;
      if (d) {
        d->force.push_back(f), d->penetration.push_back(std::max(delta, 0.0));
        d->contacts += f > 0;
        total += f, largest = std::max(largest, f);
      }
    }
    if (d && total > 0) d->largest_share = largest / total;
    return m;
  };
  double lo = 0.0, hi = 1e-2;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (moment(mid, nullptr) < torque ? lo : hi) = mid;
  }
  Distribution d;
  d.rotation = 0.5 * (lo + hi);
  moment(d.rotation, &d);
  return d;
}

// ---- internal sleeves (the output pins) -------------------------------------------------

// Pin j's arm R_o sin(alpha_j) for a turn of the output against wheel 1, with the input at
// phi_in and the output at its rigid angle -phi_in / z_s: loaded where positive.
inline std::vector<double> pin_arms(double phi_in) {
  std::vector<double> arm;
  for (int j = 0; j < 8; ++j)
    arm.push_back(kPinCircle * std::sin(M_PI / 4 * j - phi_in / kLobes - phi_in));
  return arm;
}

// The turn b - a of the output against the wheel under T_w > 0.
inline double pin_rotation(const std::vector<double>& arm, double torque) {
  double sum = 0.0;
  for (double a : arm) sum += std::pow(std::max(0.0, a), 2.5);
  return std::cbrt(std::pow(torque / (kInternalStiffness * sum), 2));
}

// The wind-up [rad] at input angle phi_in under the load T (half on each wheel).
inline double wind_up(double phi_in, double load) {
  const double sign = load < 0 ? -1.0 : 1.0, torque = 0.5 * std::abs(load);
  std::vector<SleeveContact> sleeves = conjugate_sleeves(phi_in);
  std::vector<double> arms = pin_arms(phi_in);
  for (auto& s : sleeves) s.arm *= sign;
  for (double& a : arms) a *= sign;
  return sign * (distribute(sleeves, torque).rotation + pin_rotation(arms, torque));
}

// ---- the largest forces over a lobe's worth of input angles (the dynamic peaks) ----------

struct QuasiStatic {
  double force = 0.0, penetration = 0.0;  // largest over the phases [N], [m]
};

inline QuasiStatic internal_quasi_static(double wheel_torque) {
  QuasiStatic qs;
  for (int i = 0; i < 400; ++i) {
    const double phase = M_PI / 4 * i / 400;
    double sum = 0.0, largest = 0.0;
    for (int j = 0; j < 8; ++j) {
      const double s = std::max(0.0, std::sin(phase + M_PI / 4 * j));
      sum += std::pow(s, 2.5);
      largest = std::max(largest, s);
    }
    const double c15 = wheel_torque / (kInternalStiffness * kPinCircle * sum);  // (R_o dtheta)^1.5
    qs.force = std::max(qs.force, kInternalStiffness * c15 * std::pow(largest, 1.5));
    qs.penetration = std::max(qs.penetration, std::cbrt(c15 * c15) * largest);
  }
  return qs;
}

inline QuasiStatic external_quasi_static(double wheel_torque) {
  QuasiStatic qs;
  for (int i = 0; i < 12; ++i) {
    const double phi = 0.1 + 2 * M_PI / kLobes * i / 12;  // cam angle
    const Distribution d = distribute(conjugate_sleeves(phi), wheel_torque);
    for (size_t k = 0; k < d.force.size(); ++k) {
      qs.force = std::max(qs.force, d.force[k]);
      qs.penetration = std::max(qs.penetration, d.penetration[k]);
    }
  }
  return qs;
}

}  // namespace cyclo::quasi
