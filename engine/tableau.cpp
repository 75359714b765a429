#include "engine/tableau.h"

#include <algorithm>
#include <cmath>

#include "engine/detmath.h"

namespace cyclo {

namespace {

Tableau heun() {
  Tableau t;
  t.stages = 2, t.order = 2;
  t.a[1][0] = 1.0;
  t.b = {0.5, 0.5};
  t.c = {0.0, 1.0};
  return t;
}

Tableau midpoint() {
  Tableau t;
  t.stages = 2, t.order = 2;
  t.a[1][0] = 0.5;
  t.b = {0.0, 1.0};
  t.c = {0.0, 0.5};
  return t;
}

Tableau classic_rk4() {
  Tableau t;
  t.stages = 4, t.order = 4;
  t.a[1][0] = 0.5;
  t.a[2][1] = 0.5;
  t.a[3][2] = 1.0;
  t.b = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
  t.c = {0.0, 0.5, 0.5, 1.0};
  return t;
}

// Dormand & Prince (1980), RK5(4)7M: b is the 5th-order solution, b_hat the 4th-order one.
Tableau dormand_prince() {
  Tableau t;
  t.stages = 7, t.order = 5, t.embedded = true, t.fsal = true;
  t.c = {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0};
  t.a[1] = {1.0 / 5.0};
  t.a[2] = {3.0 / 40.0, 9.0 / 40.0};
  t.a[3] = {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0};
  t.a[4] = {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0};
  t.a[5] = {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0};
  t.a[6] = {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0};
  t.b = t.a[6];
  const std::array<double, 7> b_hat = {
      5179.0 / 57600.0, 0.0,       7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0,
      187.0 / 2100.0,   1.0 / 40.0};
  for (int i = 0; i < 7; ++i) t.b_error[i] = t.b[i] - b_hat[i];
  return t;
}

// y_out = y + h sum_j w_j k_j over the non-zero weights, in stage order. The FSAL stage's
// argument and the new solution both come from here with the same weights, so they are
// the same bits.
// One pass over the vectors, each element summed as y_i + c_0 k_0i + c_1 k_1i + ... from
// the left (the bits of one Eigen `+=` per stage, without a pass per stage).
void combine(const Eigen::VectorXd& y, double h, std::span<const double> w,
             const std::array<Eigen::VectorXd, Tableau::kMaxStages>& k, Eigen::VectorXd& out) {
  double c[Tableau::kMaxStages];
  const double* term[Tableau::kMaxStages];
  int terms = 0;
  for (size_t j = 0; j < w.size(); ++j)
    if (w[j] != 0.0) c[terms] = h * w[j], term[terms++] = k[j].data();
  const Eigen::Index n = y.size();
  out.resize(n);  // a no-op at the workspace's size
  const double* y0 = y.data();
  double* o = out.data();
  if (terms == 1) {
    for (Eigen::Index i = 0; i < n; ++i) o[i] = y0[i] + c[0] * term[0][i];
  } else if (terms == 2) {
    for (Eigen::Index i = 0; i < n; ++i) o[i] = y0[i] + c[0] * term[0][i] + c[1] * term[1][i];
  } else {
    for (Eigen::Index i = 0; i < n; ++i) o[i] = y0[i];
    for (int j = 0; j < terms; ++j)
      for (Eigen::Index i = 0; i < n; ++i) o[i] += c[j] * term[j][i];
  }
}

}  // namespace

const Tableau& tableau(Integrator integrator) {
  static const Tableau rk2 = heun(), rk2m = midpoint(), rk4 = classic_rk4(),
                       dopri5 = dormand_prince();
  switch (integrator) {
    case Integrator::rk2:
      return rk2;
    case Integrator::rk2_midpoint:
      return rk2m;
    case Integrator::rk4:
      return rk4;
    case Integrator::dopri5:
      return dopri5;
  }
  return rk2;
}

RkWorkspace::RkWorkspace(int n) : y_stage(n), error(n) {
  for (auto& v : k) v.resize(n);
}

void rk_step(const Tableau& tab, OdeSystem& system, double t, double h, const Eigen::VectorXd& y,
             Eigen::VectorXd& y_new, RkWorkspace& ws) {
  const int s = tab.stages;
  for (int i = 1; i < s; ++i) {
    combine(y, h, std::span(tab.a[i]).first(i), ws.k, ws.y_stage);
    system.derivative(i, t + tab.c[i] * h, ws.y_stage, ws.k[i]);
  }
  combine(y, h, std::span(tab.b).first(s), ws.k, y_new);
  if (tab.embedded) {
    ws.error.setZero();
    for (int j = 0; j < s; ++j)
      if (tab.b_error[j] != 0.0) ws.error += (h * tab.b_error[j]) * ws.k[j];
  }
}

StepAttempt attempt_step(const Tableau& tab, OdeSystem& system, double t, double h,
                         const Eigen::VectorXd& y, Eigen::VectorXd& y_new, RkWorkspace& ws,
                         const StepControl& control) {
  rk_step(tab, system, t, h, y, y_new, ws);
  if (!tab.embedded) return {true, 0.0, h};
  const double err = error_norm(ws.error, y, y_new, control.rtol, control.atol);
  const bool accepted = err <= 1.0;  // false for NaN
  const double proposed = std::isfinite(err) ? next_step_size(h, err, tab.order) : 0.2 * h;
  return {accepted, err,
          std::clamp(accepted ? proposed : std::min(proposed, h), control.dt_min, control.dt_max)};
}

double error_norm(const Eigen::VectorXd& error, const Eigen::VectorXd& y,
                  const Eigen::VectorXd& y_new, double rtol, double atol) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < error.size(); ++i) {
    const double scale = atol + rtol * std::max(std::abs(y[i]), std::abs(y_new[i]));
    const double r = error[i] / scale;
    sum += r * r;
  }
  return std::sqrt(sum / static_cast<double>(error.size()));
}

double next_step_size(double h, double err, int order) {
  if (!(err > 0.0)) return 5.0 * h;  // exact (or no error estimate): grow at the cap
  const double factor = 0.9 * dm::pow(err, -1.0 / order);
  return h * std::clamp(factor, 0.2, 5.0);
}

}  // namespace cyclo
