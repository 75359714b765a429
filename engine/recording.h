// What a run records (MODEL.md §6-7): one row of doubles per step (the metrics over the
// steady-state window are engine/metrics.h's).
//
// Design note. A step's row mixes two kinds of value: forces, torques, powers and
// dissipation are the tableau's b-weighted average of its stage values (what the update
// actually used, so the recorded torques satisfy the momentum balance); positions,
// velocities, penetrations, stiffness, v_n and elastic energies are those at the end of the
// step (the evaluation at the new state, which is also the next step's first stage). The
// row is assembled in place in preallocated storage, since it is built and hashed at every
// step. The channel table, with units, is in engine/simulate.h.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <string>
#include <vector>

namespace cyclo {

struct Model;
struct Evaluation;

// Row layout: the summary channels, then force_ext_01.., force_int_1.., then six values
// per contact pair in the pair order of Model (external w1, external w2, internal w1,
// internal w2).
enum Channel : int {
  kTime,
  kPhiIn,
  kOmegaIn,
  kPhiOut,
  kOmegaOut,
  kTorqueIn,
  kTorqueOut,
  kHousingMoment,
  kPowerIn,
  kPowerOut,
  kPowerDissipated,
  kEnergyElastic,
  kEnergyDissipated,
  kEnergyKinetic,
  kPenetrationExtMax,
  kPenetrationIntMax,
  kForceExtMax,
  kForceIntMax,
  kPowerDamping,
  kTe,
  kCamForce1,
  kCamForce2,
  kSummaryChannels
};
enum PairField : int {
  kFn,
  kPenetration,
  kStiffness,
  kVn,
  kElastic,
  kDissipated,
  kDamping,
  kPairFields
};

class Recorder {
 public:
  explicit Recorder(const Model& m);

  // The row at t = 0, from the evaluation at the initial state.
  void start(const Eigen::VectorXd& y, const Evaluation& at_start);
  // The row of an accepted step of length h [s] ending at t with state y: stage
  // evaluations with their weights b, and the evaluation at the new state.
  void step(double t, double h, const Eigen::VectorXd& y, std::span<const Evaluation* const> stages,
            std::span<const double> weights, const Evaluation& at_end);

  std::span<const double> row() const { return row_; }
  int pair_column(int pair, PairField f) const { return pair0_ + kPairFields * pair + f; }
  // The step's stage average of wheel w's cam force in its cam frame [N] (x, y).
  const std::array<double, 2>& cam_force(int w) const { return cam_force_[w]; }

 private:
  void fill_state(const Eigen::VectorXd& y);

  const Model& m_;
  int force0_ = 0, pair0_ = 0;           // first force_ext and first pair column
  std::vector<double> row_;              // (channels)
  std::vector<double> pair_power_;       // (pairs) last step's dissipated power [W]
  std::vector<double> pair_dissipated_;  // (pairs) energy of the current contact [J]
  std::vector<double> pair_damping_power_;  // (pairs) the same of the damping term alone
  std::vector<double> pair_damping_;
  std::vector<char> pair_contact_;       // (pairs) in contact at the last row
  std::array<std::array<double, 2>, 2> cam_force_{};  // (wheels) stage averages [N]
};

}  // namespace cyclo
