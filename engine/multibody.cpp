#include "engine/multibody.h"

#include <cassert>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include "engine/detmath.h"

namespace cyclo {

namespace {

// d/dtheta (A(theta) w) = perp(A w).
inline Eigen::Vector2d perp(const Eigen::Vector2d& w) { return {-w.y(), w.x()}; }

// S x = b for symmetric positive definite S (lower triangle read), in place: S becomes its
// Cholesky factor L, b becomes x.
void cholesky_solve(Multibody::Scratch::RowMatrix& S, Eigen::VectorXd& b) {
  const int n = static_cast<int>(S.rows());
  double* a = S.data();
  for (int j = 0; j < n; ++j) {
    double* rj = a + j * n;
    double d = rj[j];
    for (int k = 0; k < j; ++k) d -= rj[k] * rj[k];
    rj[j] = std::sqrt(d);
    const double inv = 1.0 / rj[j];
    for (int i = j + 1; i < n; ++i) {
      double* ri = a + i * n;
      double x = ri[j];
      for (int k = 0; k < j; ++k) x -= ri[k] * rj[k];
      ri[j] = x * inv;
    }
  }
  for (int i = 0; i < n; ++i) {  // L y = b
    const double* ri = a + i * n;
    double x = b[i];
    for (int k = 0; k < i; ++k) x -= ri[k] * b[k];
    b[i] = x / ri[i];
  }
  for (int i = n - 1; i >= 0; --i) {  // L^T x = y
    double x = b[i];
    for (int k = i + 1; k < n; ++k) x -= a[k * n + i] * b[k];
    b[i] = x / a[i * n + i];
  }
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

Multibody::Multibody(std::vector<BodyInertia> bodies, std::vector<Joint> joints,
                     Stabilisation stab)
    : joints_(std::move(joints)), stab_(stab) {
  const int nb = static_cast<int>(bodies.size());
  for (const BodyInertia& b : bodies) {
    if (!(b.mass > 0.0 && b.inertia > 0.0)) throw std::invalid_argument("body without mass");
    inverse_mass_.insert(inverse_mass_.end(), {1.0 / b.mass, 1.0 / b.mass, 1.0 / b.inertia});
  }
  // Groups: bodies connected by joints (the ground does not connect them).
  std::vector<int> root(nb);
  std::iota(root.begin(), root.end(), 0);
  for (const Joint& j : joints_) {
    assert(j.child >= 0 && j.child < nb && j.parent < nb);
    if (j.kind == JointKind::revolute && j.parent >= 0)
      root[find_root(root, j.child)] = find_root(root, j.parent);
  }
  std::map<int, int> group_of_root;  // in order of first appearance
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    joint_row_.push_back(static_cast<int>(rows_.size()));
    driver_index_.push_back(j.kind == JointKind::driver ? driver_count_++ : -1);
    const int r = find_root(root, j.child);
    const int g = group_of_root.try_emplace(r, static_cast<int>(groups_.size())).first->second;
    if (g == static_cast<int>(groups_.size())) groups_.emplace_back();
    const int n_rows = j.kind == JointKind::revolute ? 2 : 1;
    for (int k = 0; k < n_rows; ++k) {
      const int row = static_cast<int>(rows_.size());
      const int off = row * 6;
      Row rw{static_cast<int>(ji), k, g, static_cast<int>(groups_[g].rows.size()),
             {{j.child, off}, {j.kind == JointKind::revolute ? j.parent : -1, off + 3}}};
      rows_.push_back(rw);
      groups_[g].rows.push_back(row);
    }
  }
  std::vector<char> rotating(nb, 0);
  for (const Joint& j : joints_) {
    if (j.kind != JointKind::revolute) continue;
    if (!j.child_point.isZero()) rotating[j.child] = 1;
    if (j.parent >= 0 && !j.parent_point.isZero()) rotating[j.parent] = 1;
  }
  for (int b = 0; b < nb; ++b)
    if (rotating[b]) rotating_.push_back(b);
  body_rows_.resize(nb);
  for (size_t r = 0; r < rows_.size(); ++r)
    for (const Entry& e : rows_[r].entry)
      if (e.body >= 0) body_rows_[e.body].push_back(static_cast<int>(r));
  // The terms of S = D M^-1 D^T: every pair of rows of a group that touch the same body.
  for (int b = 0; b < nb; ++b) {
    std::vector<std::pair<int, int>> touching;  // (row, jacobian offset)
    for (int r : body_rows_[b])
      for (const Entry& e : rows_[r].entry)
        if (e.body == b) touching.emplace_back(r, e.offset);
    for (size_t i = 0; i < touching.size(); ++i)
      for (size_t k = 0; k <= i; ++k) {
        const Row& ri = rows_[touching[i].first];
        const Row& rk = rows_[touching[k].first];
        pairs_.push_back({ri.group, ri.local, rk.local, touching[i].second, touching[k].second, b});
      }
  }
}

Multibody::Scratch::Scratch(const Multibody& mb)
    : minv_f(mb.coordinates()), jacobian(mb.rows_.size() * 6, 0.0) {
  for (const Group& g : mb.groups_) {
    const auto n = static_cast<Eigen::Index>(g.rows.size());
    schur.emplace_back(n, n);
    rhs.emplace_back(n);
  }
  arm.resize(mb.joints_.size() * 2, Eigen::Vector2d::Zero());
  rotation.resize(mb.bodies() * 2, 0.0);
  generalised.resize(mb.coordinates());
}

void Multibody::rotations(const double* q, Scratch& s) const {
  for (int b : rotating_) dm::sincos(q[3 * b + 2], &s.rotation[2 * b + 1], &s.rotation[2 * b]);
}

Eigen::Vector2d Multibody::arm(const Scratch& s, int body, const Eigen::Vector2d& u) const {
  if (body < 0) return u;  // the ground: a global point
  if (u.x() == 0.0 && u.y() == 0.0) return Eigen::Vector2d::Zero();
  const double cs = s.rotation[2 * body], sn = s.rotation[2 * body + 1];
  return {cs * u.x() - sn * u.y(), sn * u.x() + cs * u.y()};
}

void Multibody::jacobian(const double* q, Scratch& s) const {
  rotations(q, s);
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    const int row = joint_row_[ji];
    double* dc = &s.jacobian[row * 6];  // child entry of the first row
    if (j.kind == JointKind::driver) {
      dc[0] = 0.0, dc[1] = 0.0, dc[2] = 1.0;
      continue;
    }
    // Arms A u of the attachment points, global [m].
    Eigen::Vector2d& wc = s.arm[2 * ji];
    Eigen::Vector2d& wp = s.arm[2 * ji + 1];
    wc = arm(s, j.child, j.child_point);
    wp = arm(s, j.parent, j.parent_point);
    const Eigen::Vector2d pc = perp(wc), pp = perp(wp);
    double* dp = dc + 3;  // parent entry of the first row
    dc[0] = 1.0, dc[1] = 0.0, dc[2] = pc.x();
    dp[0] = -1.0, dp[1] = 0.0, dp[2] = -pp.x();
    dc[6] = 0.0, dc[7] = 1.0, dc[8] = pc.y();
    dp[6] = 0.0, dp[7] = -1.0, dp[8] = -pp.y();
  }
}

double Multibody::gamma(int row, const double* q, const double* v,
                        std::span<const DriverMotion> drivers, const Scratch& s) const {
  const Row& rw = rows_[row];
  const Joint& j = joints_[rw.joint];
  const int k = rw.component;
  double g = 0.0, c = 0.0, c_dot = 0.0;
  if (j.kind == JointKind::driver) {
    const DriverMotion& d = drivers[driver_index_[rw.joint]];
    g = d.acceleration;
    c = q[3 * j.child + 2] - d.angle;
    c_dot = v[3 * j.child + 2] - d.speed;
  } else {
    const Eigen::Vector2d& wc = s.arm[2 * rw.joint];
    const Eigen::Vector2d& wp = s.arm[2 * rw.joint + 1];
    const double omega_c = v[3 * j.child + 2];
    g = wc[k] * omega_c * omega_c;
    c = q[3 * j.child + k] + wc[k];
    c_dot = v[3 * j.child + k] + perp(wc)[k] * omega_c;
    if (j.parent >= 0) {
      const double omega_p = v[3 * j.parent + 2];
      g -= wp[k] * omega_p * omega_p;
      c -= q[3 * j.parent + k] + wp[k];
      c_dot -= v[3 * j.parent + k] + perp(wp)[k] * omega_p;
    } else {
      c -= wp[k];
    }
  }
  if (stab_.alpha != 0.0 || stab_.beta != 0.0) g -= stab_.alpha * c_dot + stab_.beta * c;
  return g;
}

void Multibody::solve(const double* q, const double* v, std::span<const DriverMotion> drivers,
                      const double* force, double* acceleration, double* lambda,
                      Scratch& s) const {
  assert(static_cast<int>(drivers.size()) == driver_count_);
  jacobian(q, s);
  const int n = coordinates();
  for (int i = 0; i < n; ++i) s.minv_f[i] = inverse_mass_[i] * force[i];
  for (size_t g = 0; g < groups_.size(); ++g) s.schur[g].setZero();
  for (size_t r = 0; r < rows_.size(); ++r) {
    const Row& rw = rows_[r];
    double x = gamma(static_cast<int>(r), q, v, drivers, s);
    for (const Entry& e : rw.entry)
      if (e.body >= 0)
        for (int k = 0; k < 3; ++k) x -= s.jacobian[e.offset + k] * s.minv_f[3 * e.body + k];
    s.rhs[rw.group][rw.local] = x;
  }
  for (const Pair& p : pairs_) {
    const double* dr = &s.jacobian[p.entry_r];
    const double* dc = &s.jacobian[p.entry_c];
    const double* im = &inverse_mass_[3 * p.body];
    s.schur[p.group](p.r, p.c) += dr[0] * im[0] * dc[0] + dr[1] * im[1] * dc[1] +
                                  dr[2] * im[2] * dc[2];
  }
  for (size_t g = 0; g < groups_.size(); ++g) {
    cholesky_solve(s.schur[g], s.rhs[g]);
    const Group& grp = groups_[g];
    for (size_t i = 0; i < grp.rows.size(); ++i) lambda[grp.rows[i]] = s.rhs[g][i];
  }
  // a = M^-1 (F + D^T lambda).
  for (int i = 0; i < n; ++i) s.generalised[i] = force[i];
  for (size_t r = 0; r < rows_.size(); ++r)
    for (const Entry& e : rows_[r].entry)
      if (e.body >= 0)
        for (int k = 0; k < 3; ++k)
          s.generalised[3 * e.body + k] += s.jacobian[e.offset + k] * lambda[r];
  for (int i = 0; i < n; ++i) acceleration[i] = inverse_mass_[i] * s.generalised[i];
}

void Multibody::residual(const double* q, std::span<const DriverMotion> drivers, double* out,
                         Scratch& s) const {
  rotations(q, s);
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    const int row = joint_row_[ji];
    if (j.kind == JointKind::driver) {
      out[row] = q[3 * j.child + 2] - drivers[driver_index_[ji]].angle;
      continue;
    }
    Eigen::Vector2d pos =
        Eigen::Vector2d(q[3 * j.child], q[3 * j.child + 1]) + arm(s, j.child, j.child_point);
    pos -= arm(s, j.parent, j.parent_point);
    if (j.parent >= 0) pos -= Eigen::Vector2d(q[3 * j.parent], q[3 * j.parent + 1]);
    out[row] = pos.x();
    out[row + 1] = pos.y();
  }
}

}  // namespace cyclo
