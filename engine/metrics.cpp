#include "engine/metrics.h"

#include <algorithm>
#include <cmath>

#include "engine/model.h"
#include "engine/recording.h"

namespace cyclo {

void Statistic::add(double w, double x) {
  if (weight == 0.0) min = max = x;
  min = std::min(min, x), max = std::max(max, x);
  weight += w;
  const double delta = x - mean;
  mean += w / weight * delta;
  m2 += w * delta * (x - mean);
  square += w * x * x;
}

double Statistic::std() const { return std::sqrt(m2 / weight); }
double Statistic::rms() const { return std::sqrt(square / weight); }

namespace {

using Opt = std::optional<double>;
using In = MetricInputs;

Opt when(bool defined, double v) { return defined ? Opt(v) : Opt(); }
// A statistic of the window; undefined when the window holds no step.
Opt windowed(const In& in, double v) { return when(in.rows > 0, v); }
Opt ratio(const In& in, double num, double den) { return when(in.rows > 0 && den != 0.0, num / den); }

constexpr MetricDefinition kMetrics[] = {
    {"converged", "Converged (1 = yes)", "", "1 when the run reached solver.t_end, else 0", 1,
     [](const In& in) { return Opt(in.converged ? 1.0 : 0.0); }},
    {"convergence_time", "Convergence time", "s", "the time of divergence, or the end time", 1,
     [](const In& in) { return Opt(in.end_time); }},
    {"speed_ratio", "Speed ratio", "",
     "Δphi_out / Δphi_in over the window (the kinematic ratio), about −1/15", 2,
     [](const In& in) { return ratio(in, in.phi_out1 - in.phi_out0, in.phi_in1 - in.phi_in0); }},
    {"torque_out_mean", "Output torque, mean", "N m", "mean output torque", 1,
     [](const In& in) { return windowed(in, in.torque_out.mean); }},
    {"torque_out_std", "Output torque, standard deviation", "N m",
     "standard deviation of the output torque", 1,
     [](const In& in) { return windowed(in, in.torque_out.std()); }},
    {"torque_out_min", "Output torque, minimum", "N m", "smallest output torque", 1,
     [](const In& in) { return windowed(in, in.torque_out.min); }},
    {"torque_out_max", "Output torque, maximum", "N m", "largest output torque", 1,
     [](const In& in) { return windowed(in, in.torque_out.max); }},
    {"torque_out_p2p", "Output torque, peak to peak", "N m",
     "output torque ripple, largest minus smallest", 1,
     [](const In& in) { return windowed(in, in.torque_out.max - in.torque_out.min); }},
    {"torque_out_rms", "Output torque, RMS", "N m", "root mean square of the output torque", 1,
     [](const In& in) { return windowed(in, in.torque_out.rms()); }},
    {"torque_in_mean", "Input torque, mean", "N m", "mean input (driver) torque", 1,
     [](const In& in) { return windowed(in, in.torque_in.mean); }},
    {"torque_in_std", "Input torque, standard deviation", "N m",
     "standard deviation of the input torque", 1,
     [](const In& in) { return windowed(in, in.torque_in.std()); }},
    {"torque_in_p2p", "Input torque, peak to peak", "N m",
     "input torque ripple, largest minus smallest", 1,
     [](const In& in) { return windowed(in, in.torque_in.max - in.torque_in.min); }},
    {"efficiency", "Efficiency", "", "mean(power_out) / mean(power_in)", 1,
     [](const In& in) { return ratio(in, in.power_out.mean, in.power_in.mean); }},
    {"housing_moment_mean", "Housing moment, mean", "N m", "mean moment on the housing", 1,
     [](const In& in) { return windowed(in, in.housing.mean); }},
    {"energy_elastic_peak", "Contact elastic energy, peak", "J",
     "largest per-pair elastic energy in the window", 1,
     [](const In& in) { return windowed(in, in.peak_elastic); }},
    {"energy_dissipated_peak", "Dissipated energy per contact, peak", "J",
     "largest per-contact dissipated energy in the window", 1,
     [](const In& in) { return windowed(in, in.peak_dissipated); }},
    {"energy_damping_peak", "Damping energy per contact, peak", "J",
     "largest per-contact energy of the damping term alone (eq. 21) in the window", 1,
     [](const In& in) { return windowed(in, in.peak_damping); }},
    {"energy_balance_error", "Energy balance error (share of input work)", "",
     "|W_in − W_out − D − ΔE_kin − ΔU| / W_in over the window", 1,
     [](const In& in) {
       const double balance = in.work_in - in.work_out - in.dissipated -
                              (in.last_kinetic - in.first_kinetic) -
                              (in.last_elastic - in.first_elastic);
       return when(in.rows > 0 && in.work_in != 0.0, std::abs(balance) / std::abs(in.work_in));
     }},
    {"force_ext_peak", "Force on the external sleeves, peak", "N",
     "largest force on an external sleeve", 1,
     [](const In& in) { return windowed(in, in.peak_force_ext); }},
    {"force_int_peak", "Force on the internal sleeves, peak", "N",
     "largest force on an internal sleeve (an output pin)", 1,
     [](const In& in) { return windowed(in, in.peak_force_int); }},
    {"penetration_ext_peak", "Penetration, external sleeves, peak", "m",
     "largest external penetration", 1,
     [](const In& in) { return windowed(in, in.peak_penetration_ext); }},
    {"penetration_int_peak", "Penetration, internal sleeves, peak", "m",
     "largest internal penetration", 1,
     [](const In& in) { return windowed(in, in.peak_penetration_int); }},
    {"stiffness_min", "Contact stiffness, minimum", "N/m^p", "smallest stiffness of an active contact",
     1, [](const In& in) { return when(in.contacts > 0, in.stiffness_min); }},
    {"stiffness_max", "Contact stiffness, maximum", "N/m^p", "largest stiffness of an active contact",
     1, [](const In& in) { return when(in.contacts > 0, in.stiffness_max); }},
    {"radius_bounded_share", "Share of contacts with bounded R", "",
     "share of contact evaluations whose R or R* was bounded", 1,
     [](const In& in) {
       return when(in.contacts > 0,
                   static_cast<double>(in.bounded) / static_cast<double>(in.contacts));
     }},
    {"constraint_violation_max", "Largest constraint violation", "m or rad",
     "largest constraint residual over the run", 1,
     [](const In& in) { return Opt(in.constraint_violation); }},
    {"steps", "Steps", "", "accepted integrator steps", 1,
     [](const In& in) { return Opt(static_cast<double>(in.steps)); }},
    {"rejected_steps", "Rejected steps", "", "rejected integrator steps (dopri5)", 1,
     [](const In& in) { return Opt(static_cast<double>(in.rejected_steps)); }},
};

}  // namespace

std::span<const MetricDefinition> metric_table() { return kMetrics; }

// Retired definitions, oldest first.
constexpr MetricDefinition kRetired[] = {
    // Biased by RK2's end-of-step speeds by about 0.1%, a bias that varies across a sweep.
    {"speed_ratio", "Speed ratio", "", "mean(omega_out) / mean(omega_in), about −1/15", 1,
     nullptr},
};

std::span<const MetricDefinition> retired_metric_definitions() { return kRetired; }

MetricsAccumulator::MetricsAccumulator(const Model& m, const Recorder& r)
    : m_(m),
      r_(r),
      window_begin_(m.options.metrics.window[0]),
      window_end_(m.options.metrics.window[1]) {}

void MetricsAccumulator::add(std::span<const double> row, double h, const Evaluation& end,
                             double constraint_violation) {
  in_.constraint_violation = std::max(in_.constraint_violation, constraint_violation);
  const double t = row[kTime];
  const double phi_in_before = last_phi_in_, phi_out_before = last_phi_out_;
  last_phi_in_ = row[kPhiIn], last_phi_out_ = row[kPhiOut];
  if (t < window_begin_ || t > window_end_ || h == 0.0) return;
  if (in_.rows == 0) in_.phi_in0 = phi_in_before, in_.phi_out0 = phi_out_before;
  in_.phi_in1 = row[kPhiIn], in_.phi_out1 = row[kPhiOut];
  in_.torque_out.add(h, row[kTorqueOut]);
  in_.torque_in.add(h, row[kTorqueIn]);
  in_.power_in.add(h, row[kPowerIn]);
  in_.power_out.add(h, row[kPowerOut]);
  in_.housing.add(h, row[kHousingMoment]);
  for (int p = 0; p < m_.pairs(); ++p) {
    in_.peak_elastic = std::max(in_.peak_elastic, row[r_.pair_column(p, kElastic)]);
    in_.peak_dissipated = std::max(in_.peak_dissipated, row[r_.pair_column(p, kDissipated)]);
    in_.peak_damping = std::max(in_.peak_damping, row[r_.pair_column(p, kDamping)]);
    if (!end.contact[p]) continue;
    const double k = end.stiffness[p];
    if (in_.contacts == 0) in_.stiffness_min = in_.stiffness_max = k;
    in_.stiffness_min = std::min(in_.stiffness_min, k);
    in_.stiffness_max = std::max(in_.stiffness_max, k);
    ++in_.contacts;
    in_.bounded += end.bounded[p];
  }
  in_.peak_force_ext = std::max(in_.peak_force_ext, row[kForceExtMax]);
  in_.peak_force_int = std::max(in_.peak_force_int, row[kForceIntMax]);
  in_.peak_penetration_ext = std::max(in_.peak_penetration_ext, row[kPenetrationExtMax]);
  in_.peak_penetration_int = std::max(in_.peak_penetration_int, row[kPenetrationIntMax]);
  if (in_.rows == 0) {
    in_.first_kinetic = row[kEnergyKinetic];
    in_.first_elastic = row[kEnergyElastic];
  } else {
    const double dt = t - last_t_;
    in_.work_in += 0.5 * (last_power_in_ + row[kPowerIn]) * dt;
    in_.work_out += 0.5 * (last_power_out_ + row[kPowerOut]) * dt;
    in_.dissipated += 0.5 * (last_power_dissipated_ + row[kPowerDissipated]) * dt;
  }
  ++in_.rows;
  last_t_ = t;
  last_power_in_ = row[kPowerIn];
  last_power_out_ = row[kPowerOut];
  last_power_dissipated_ = row[kPowerDissipated];
  in_.last_kinetic = row[kEnergyKinetic];
  in_.last_elastic = row[kEnergyElastic];
}

std::vector<std::optional<double>> MetricsAccumulator::finish(bool converged, double end_time,
                                                              long steps, long rejected_steps) {
  in_.converged = converged;
  in_.end_time = end_time;
  in_.steps = steps;
  in_.rejected_steps = rejected_steps;
  std::vector<std::optional<double>> out;
  for (const MetricDefinition& d : metric_table()) out.push_back(d.value(in_));
  return out;
}

}  // namespace cyclo
