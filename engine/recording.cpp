#include "engine/recording.h"

#include <algorithm>
#include <cmath>

#include "engine/detmath.h"
#include "engine/model.h"
#include "engine/simulate.h"
#include "engine/tableau.h"

namespace cyclo {

namespace {

std::string padded(int number, size_t width) {
  std::string s = std::to_string(number);
  if (s.size() < width) s.insert(0, width - s.size(), '0');
  return s;
}

// The row's channel names for a gearbox of these sleeve and pin counts.
std::vector<std::string> names_for(int sleeves_ext, int sleeves_int) {
  std::vector<std::string> names = {"t",
                                    "phi_in",
                                    "omega_in",
                                    "phi_out",
                                    "omega_out",
                                    "torque_in",
                                    "torque_out",
                                    "housing_moment",
                                    "power_in",
                                    "power_out",
                                    "power_dissipated",
                                    "energy_elastic",
                                    "energy_dissipated",
                                    "energy_kinetic",
                                    "penetration_ext_max",
                                    "penetration_int_max",
                                    "force_ext_max",
                                    "force_int_max",
                                    "power_damping",
                                    "te",
                                    "cam_force_w1",
                                    "cam_force_w2"};
  const size_t width = std::max<size_t>(2, std::to_string(sleeves_ext).size());
  for (int k = 0; k < sleeves_ext; ++k) names.push_back("force_ext_" + padded(k + 1, width));
  for (int j = 0; j < sleeves_int; ++j) names.push_back("force_int_" + std::to_string(j + 1));
  static constexpr const char* kFields[kPairFields] = {
      "fn_", "penetration_", "stiffness_", "vn_", "elastic_", "dissipated_", "damping_"};
  auto pair = [&](const std::string& suffix) {
    for (const char* f : kFields) names.push_back(f + suffix);
  };
  for (int w = 0; w < kWheels; ++w)
    for (int k = 0; k < sleeves_ext; ++k)
      pair("w" + std::to_string(w + 1) + "_" + padded(k + 1, width));
  for (int w = 0; w < kWheels; ++w)
    for (int j = 0; j < sleeves_int; ++j)
      pair("w" + std::to_string(w + 1) + "_i" + std::to_string(j + 1));
  return names;
}

}  // namespace

std::vector<std::string> channel_names(const Model& m) {
  return names_for(m.sleeves_ext, m.sleeves_int);
}

std::vector<std::string> channel_names(const Case& c) {
  return names_for(c.gearbox.sleeves, c.gearbox.output.pins);
}

// ---- Recorder --------------------------------------------------------------------------

Recorder::Recorder(const Model& m)
    : m_(m),
      force0_(kSummaryChannels),
      pair0_(kSummaryChannels + m.sleeves_ext + m.sleeves_int),
      row_(pair0_ + kPairFields * m.pairs(), 0.0),
      pair_power_(m.pairs(), 0.0),
      pair_dissipated_(m.pairs(), 0.0),
      pair_damping_power_(m.pairs(), 0.0),
      pair_damping_(m.pairs(), 0.0),
      pair_contact_(m.pairs(), 0) {}

void Recorder::fill_state(const Eigen::VectorXd& y) {
  const int nq = m_.mechanism.coordinates();
  row_[kPhiIn] = y[3 * Model::kInput + 2];
  row_[kOmegaIn] = y[nq + 3 * Model::kInput + 2];
  row_[kPhiOut] = y[3 * Model::kOutput + 2];
  row_[kOmegaOut] = y[nq + 3 * Model::kOutput + 2];
  row_[kEnergyKinetic] = kinetic_energy(m_, y);
  // Transmission error (MODEL.md §11) [arcsec], > 0 when the output lags.
  constexpr double kArcsec = 180.0 * 3600.0 / dm::pi;
  row_[kTe] = (row_[kPhiOut] + row_[kPhiIn] / m_.lobes - m_.te_reference) * kArcsec;
}

void Recorder::start(const Eigen::VectorXd& y, const Evaluation& e) {
  const Evaluation* stages[] = {&e};
  const double weights[] = {1.0};
  step(0.0, 0.0, y, stages, weights, e);
}

void Recorder::step(double t, double h, const Eigen::VectorXd& y,
                    std::span<const Evaluation* const> stages, std::span<const double> weights,
                    const Evaluation& end) {
  row_[kTime] = t;
  fill_state(y);
  // Stage averages: torques, powers, forces, dissipated power, over the stages of non-zero
  // weight, each value summed in stage order.
  const Evaluation* stage[Tableau::kMaxStages];
  double weight[Tableau::kMaxStages];
  int n = 0;
  for (size_t i = 0; i < stages.size(); ++i)
    if (weights[i] != 0.0) stage[n] = stages[i], weight[n++] = weights[i];
  double torque_in = 0.0, torque_out = 0.0, housing = 0.0, power_in = 0.0, power_out = 0.0,
         power_dissipated = 0.0, power_damping = 0.0;
  double cam[kWheels][3] = {};  // stage averages: x, y, magnitude
  for (int i = 0; i < n; ++i) {
    const double b = weight[i];
    const Evaluation& e = *stage[i];
    for (int w = 0; w < kWheels; ++w) {
      cam[w][0] += b * e.cam_force[w].x(), cam[w][1] += b * e.cam_force[w].y();
      cam[w][2] += b * e.cam_force[w].norm();
    }
    torque_in += b * e.torque_in;
    torque_out += b * e.torque_out;
    housing += b * e.housing_moment;
    power_in += b * e.power_in;
    power_out += b * e.power_out;
    power_dissipated += b * e.power_dissipated;
    power_damping += b * e.power_damping;
  }
  // The sleeve forces and their maxima (externals first).
  const int n_sleeves = m_.sleeves_ext + m_.sleeves_int;
  double force_ext = 0.0, force_int = 0.0;
  for (int k = 0; k < n_sleeves; ++k) {
    double f = 0.0;
    for (int i = 0; i < n; ++i) f += weight[i] * stage[i]->sleeve_force[k].norm();
    row_[force0_ + k] = f;
    double& largest = k < m_.sleeves_ext ? force_ext : force_int;
    largest = std::max(largest, f);
  }
  row_[kForceExtMax] = force_ext;
  row_[kForceIntMax] = force_int;
  for (int w = 0; w < kWheels; ++w) cam_force_[w] = {cam[w][0], cam[w][1]};
  row_[kCamForce1] = cam[0][2];
  row_[kCamForce2] = cam[1][2];
  row_[kTorqueIn] = torque_in;
  row_[kTorqueOut] = torque_out;
  row_[kHousingMoment] = housing;
  row_[kPowerIn] = power_in;
  row_[kPowerOut] = power_out;
  // Dissipated energy: trapezoid over the stage-averaged powers of consecutive steps (eq. 22).
  row_[kEnergyDissipated] =
      h == 0.0 ? 0.0
               : row_[kEnergyDissipated] + 0.5 * (row_[kPowerDissipated] + power_dissipated) * h;
  row_[kPowerDissipated] = power_dissipated;
  row_[kPowerDamping] = power_damping;
  // Per pair: the stage-averaged force and powers, then the end-of-step values; a pair's
  // dissipated energies restart when its contact does. With the largest penetrations
  // (externals, internals) and the elastic energy, summed in pair order.
  double pen_ext = 0.0, pen_int = 0.0, elastic = 0.0;
  const int n_ext = kWheels * m_.sleeves_ext;
  for (int p = 0; p < m_.pairs(); ++p) {
    double fn = 0.0, power = 0.0, damping = 0.0;
    for (int i = 0; i < n; ++i) {
      const Evaluation& e = *stage[i];
      if (e.force[p] == 0.0 && e.dissipation[p] == 0.0) continue;
      fn += weight[i] * e.force[p];
      power += weight[i] * e.dissipation[p];
      damping += weight[i] * e.damping[p];
    }
    double* c = &row_[pair_column(p, kFn)];
    c[kFn] = fn;
    c[kPenetration] = end.penetration[p];
    c[kStiffness] = end.stiffness[p];
    c[kVn] = end.normal_velocity[p];
    c[kElastic] = end.elastic[p];
    if (end.contact[p]) {
      const bool going_on = pair_contact_[p];
      pair_dissipated_[p] =
          (going_on ? pair_dissipated_[p] : 0.0) + 0.5 * (pair_power_[p] + power) * h;
      pair_damping_[p] =
          (going_on ? pair_damping_[p] : 0.0) + 0.5 * (pair_damping_power_[p] + damping) * h;
    } else {
      pair_dissipated_[p] = 0.0;
      pair_damping_[p] = 0.0;
    }
    c[kDissipated] = pair_dissipated_[p];
    c[kDamping] = pair_damping_[p];
    pair_power_[p] = power;
    pair_damping_power_[p] = damping;
    pair_contact_[p] = end.contact[p];
    double& pen = p < n_ext ? pen_ext : pen_int;
    pen = std::max(pen, c[kPenetration]);
    elastic += c[kElastic];
  }
  row_[kPenetrationExtMax] = pen_ext;
  row_[kPenetrationIntMax] = pen_int;
  row_[kEnergyElastic] = elastic;
}

}  // namespace cyclo
