#include "engine/multibody.h"

#include <Eigen/LU>  // Matrix3d::inverse
#include <bit>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>  // std::erase_if
#include <stdexcept>

#include "engine/detmath.h"

namespace cyclo {

namespace {

// d/dtheta (A(theta) w) = perp(A w).
inline Eigen::Vector2d perp(const Eigen::Vector2d& w) {
  return {-w.y(), w.x()};
}

}  // namespace

Multibody::Multibody(std::vector<BodyInertia> bodies, std::vector<Joint> joints, Stabilisation stab)
    : joints_(std::move(joints)), stab_(stab) {
  const int nb = static_cast<int>(bodies.size());
  for (const BodyInertia& b : bodies) {
    if (!(b.mass > 0.0 && b.inertia > 0.0)) throw std::invalid_argument("body without mass");
    mass_.insert(mass_.end(), {b.mass, b.mass, b.inertia});
  }
  // Rows of D, in joint order.
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    assert(j.child >= 0 && j.child < nb && j.parent < nb);
    joint_row_.push_back(static_cast<int>(rows_.size()));
    driver_index_.push_back(j.kind == JointKind::driver ? driver_count_++ : -1);
    const int n_rows = j.kind == JointKind::revolute ? 2 : 1;
    const int parent = j.kind == JointKind::revolute ? j.parent : -1;
    for (int k = 0; k < n_rows; ++k) {
      const int off = static_cast<int>(rows_.size()) * 6;
      rows_.push_back({static_cast<int>(ji), k, {{j.child, off}, {parent, off + 3}}});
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
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    if (j.kind == JointKind::revolute &&
        (!j.child_point.isZero() || (j.parent >= 0 && !j.parent_point.isZero())))
      turning_joints_.push_back(static_cast<int>(ji));
  }

  // Nodes: the bodies, one node for each body's ground rows, one per body-body joint.
  nodes_.resize(nb);
  std::vector<int> ground_node(nb, -1);
  std::vector<std::vector<int>> adjacent(nb);
  auto add_node = [&](std::vector<int> rows, std::initializer_list<int> touched) {
    const int id = static_cast<int>(nodes_.size());
    Node node;
    node.joint = true;
    node.rows = std::move(rows);
    nodes_.push_back(std::move(node));
    adjacent.emplace_back();
    for (int b : touched) adjacent[id].push_back(b), adjacent[b].push_back(id);
    return id;
  };
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    const int r0 = joint_row_[ji];
    if (j.kind == JointKind::revolute && j.parent >= 0) {
      add_node({r0, r0 + 1}, {j.child, j.parent});
      continue;
    }
    std::vector<int> rows = {r0};
    if (j.kind == JointKind::revolute) rows.push_back(r0 + 1);
    if (ground_node[j.child] < 0) {
      ground_node[j.child] = add_node(rows, {j.child});
    } else {
      std::vector<int>& g = nodes_[ground_node[j.child]].rows;
      g.insert(g.end(), rows.begin(), rows.end());
      if (g.size() > 3) throw std::invalid_argument("more than three ground rows on one body");
    }
  }
  // Trees: from a ground node (or, for a free group, from a body) outwards; a second ground
  // node or a node reached twice is a closed loop, which this elimination cannot take.
  const int n_nodes = static_cast<int>(nodes_.size());
  std::vector<char> seen(n_nodes, 0), grounded(n_nodes, 0);
  for (int g : ground_node)
    if (g >= 0) grounded[g] = 1;
  std::vector<int> queue;
  auto grow = [&](int root) {
    size_t head = queue.size();
    queue.push_back(root);
    seen[root] = 1;
    for (; head < queue.size(); ++head) {
      const int v = queue[head];
      for (int u : adjacent[v]) {
        if (u == nodes_[v].parent) continue;
        if (seen[u] || grounded[u])
          throw std::invalid_argument("closed kinematic loop: the joints do not form trees");
        seen[u] = 1;
        nodes_[u].parent = v;
        queue.push_back(u);
      }
    }
  };
  for (int b = 0; b < nb; ++b)
    if (ground_node[b] >= 0 && !seen[ground_node[b]]) grow(ground_node[b]);
  for (int b = 0; b < nb; ++b)
    if (!seen[b]) grow(b);
  order_.assign(queue.rbegin(), queue.rend());  // leaves first
  // Each edge joins a joint node and a body: the D entries of the joint's rows on the body.
  for (int i = 0; i < n_nodes; ++i) {
    Node& node = nodes_[i];
    if (node.parent < 0) continue;
    const int joint = node.joint ? i : node.parent;
    const int body = node.joint ? node.parent : i;
    for (int r : nodes_[joint].rows)
      for (const Entry& e : rows_[r].entry)
        if (e.body == body) node.edge_offsets.push_back(e.offset);
  }
  // Sleeves (a body without children on one revolute joint at its centre) are eliminated in
  // closed form, outside the tree: their body follows the joint's point, a_xy = gamma + G a_P
  // with G = [I2, perp(w)] on the parent P (w its arm; nothing for the ground), so that P
  // sees the mass m G^T G and the force G^T (F_xy - m gamma), and lambda = m a_xy - F_xy.
  std::vector<int> children(n_nodes, 0);
  for (const Node& node : nodes_)
    if (node.parent >= 0) ++children[node.parent];
  std::vector<char> sleeve(n_nodes, 0);
  for (int b = 0; b < nb; ++b) {
    const int node = nodes_[b].parent;
    if (children[b] != 0 || node < 0 || nodes_[node].rows.size() != 2) continue;
    const int ji = rows_[nodes_[node].rows[0]].joint;
    const Joint& j = joints_[ji];
    if (j.kind != JointKind::revolute || j.child != b || !j.child_point.isZero() ||
        rows_[nodes_[node].rows[1]].joint != ji)
      continue;
    sleeves_.push_back({b, node, j.parent, static_cast<int>(ji),
                        j.parent >= 0 && !j.parent_point.isZero()});
    sleeve[b] = sleeve[node] = 1;
  }
  std::erase_if(order_, [&](int i) { return sleeve[i] != 0; });
  for (int k = 0; k < static_cast<int>(sleeves_.size()); ++k) {
    const Sleeve& sl = sleeves_[k];
    if (sl.parent < 0) continue;
    if (sleeve_runs_.empty() || sleeve_runs_.back().parent != sl.parent ||
        sleeve_runs_.back().end != k)
      sleeve_runs_.push_back({sl.parent, k, k, false});
    sleeve_runs_.back().end = k + 1;
    sleeve_runs_.back().turning |= sl.turning;
  }
  row_slot_.resize(rows_.size());
  for (int i = nb; i < n_nodes; ++i) {
    const std::vector<int>& rows = nodes_[i].rows;
    for (size_t k = 0; k < rows.size(); ++k) row_slot_[rows[k]] = {i, static_cast<int>(k)};
    if (rows.size() < 3 && !sleeve[i]) padded_.push_back(i);
  }
  // A block is fixed when none of its D entries turns with the body: the joint's point on
  // the body is its centre (a ground point is global, a driver row is (0, 0, 1)).
  coupling_fixed_.assign(n_nodes, 1);
  for (int i = 0; i < n_nodes; ++i) {
    if (nodes_[i].parent < 0) continue;
    const int joint = nodes_[i].joint ? i : nodes_[i].parent;
    const int body = nodes_[i].joint ? nodes_[i].parent : i;
    for (int r : nodes_[joint].rows) {
      const Joint& j = joints_[rows_[r].joint];
      if (j.kind == JointKind::revolute &&
          !(body == j.child ? j.child_point : j.parent_point).isZero())
        coupling_fixed_[i] = 0;
    }
  }
  pivot_fixed_.assign(n_nodes, 1);  // leaves first: a child is final before its parent
  for (const Sleeve& sl : sleeves_)
    if (sl.turning) pivot_fixed_[sl.parent] = 0;
  for (int i : order_)
    if (nodes_[i].parent >= 0 && !factor_fixed(i)) pivot_fixed_[nodes_[i].parent] = 0;
  // The constant part of the elimination, in the order of factor().
  Scratch s(*this);
  const std::vector<double> q0(coordinates(), 0.0);
  jacobian(q0.data(), s);
  base_pivot_.resize(n_nodes);
  fixed_pivot_.resize(n_nodes);
  fixed_factor_.resize(n_nodes);
  for (int i = 0; i < n_nodes; ++i) {
    if (!nodes_[i].joint) {
      base_pivot_[i] = Eigen::Vector3d(mass_[3 * i], mass_[3 * i + 1], mass_[3 * i + 2]).asDiagonal();
    } else {  // a joint's 0, padded to 3 x 3 with 1
      base_pivot_[i].setZero();
      for (size_t k = nodes_[i].rows.size(); k < 3; ++k) base_pivot_[i](k, k) = 1.0;
    }
  }
  for (const Sleeve& sl : sleeves_)
    if (sl.parent >= 0 && !sl.turning) add_sleeve_mass(sl, s, base_pivot_[sl.parent]);
  for (int i : order_) {
    const int p = nodes_[i].parent;
    if (pivot_fixed_[i]) fixed_pivot_[i] = base_pivot_[i].inverse();
    if (p >= 0 && factor_fixed(i)) {
      const Eigen::Matrix3d h = coupling(i, s);
      fixed_factor_[i].noalias() = fixed_pivot_[i] * h;
      base_pivot_[p].noalias() -= h.transpose() * fixed_factor_[i];
    }
    if (!pivot_fixed_[i] || (p >= 0 && !coupling_fixed_[i])) varying_.push_back(i);
  }
}

Multibody::Scratch::Scratch(const Multibody& mb)
    : jacobian(mb.rows_.size() * 6, 0.0),
      arm(mb.joints_.size() * 2, Eigen::Vector2d::Zero()),
      rotation(mb.bodies() * 2, 0.0),
      angle(mb.bodies(), std::numeric_limits<double>::quiet_NaN()),
      pivot(mb.nodes_.size()),
      coupling(mb.nodes_.size()),
      factor(mb.nodes_.size()),
      x(mb.nodes_.size(), Eigen::Vector3d::Zero()),
      gamma(mb.rows_.size(), 0.0) {
  // The D entries and arms that do not turn, once (jacobian() writes the others).
  for (size_t ji = 0; ji < mb.joints_.size(); ++ji) mb.joint_jacobian(static_cast<int>(ji), *this);
}

// An angle the last call saw (bit for bit: sin -0 is -0) keeps its cos and sin: the
// residual after a step is taken at the state the step's last solve had.
void Multibody::rotations(const double* q, Scratch& s) const {
  for (int b : rotating_) {
    const double angle = q[3 * b + 2];
    if (std::bit_cast<std::uint64_t>(angle) == std::bit_cast<std::uint64_t>(s.angle[b])) continue;
    dm::sincos(angle, &s.rotation[2 * b + 1], &s.rotation[2 * b]);
    s.angle[b] = angle;
  }
}

Eigen::Vector2d Multibody::arm(const Scratch& s, int body, const Eigen::Vector2d& u) const {
  if (body < 0) return u;  // the ground: a global point
  if (u.x() == 0.0 && u.y() == 0.0) return Eigen::Vector2d::Zero();
  const double cs = s.rotation[2 * body], sn = s.rotation[2 * body + 1];
  return {cs * u.x() - sn * u.y(), sn * u.x() + cs * u.y()};
}

void Multibody::jacobian(const double* q, Scratch& s) const {
  rotations(q, s);
  for (int ji : turning_joints_) joint_jacobian(ji, s);
}

void Multibody::joint_jacobian(int ji, Scratch& s) const {
  const Joint& j = joints_[ji];
  const int row = joint_row_[ji];
  double* dc = &s.jacobian[row * 6];  // child entry of the first row
  if (j.kind == JointKind::driver) {
    dc[0] = 0.0, dc[1] = 0.0, dc[2] = 1.0;
    return;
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

void Multibody::gammas(const double* q, const double* v, std::span<const DriverMotion> drivers,
                       Scratch& s) const {
  const bool stabilised = stab_.alpha != 0.0 || stab_.beta != 0.0;
  for (size_t ji = 0; ji < joints_.size(); ++ji) {
    const Joint& j = joints_[ji];
    double* g = &s.gamma[joint_row_[ji]];
    const int c = 3 * j.child;
    if (j.kind == JointKind::driver) {
      const DriverMotion& d = drivers[driver_index_[ji]];
      g[0] = d.acceleration;
      if (stabilised)
        g[0] -= stab_.alpha * (v[c + 2] - d.speed) + stab_.beta * (q[c + 2] - d.angle);
      continue;
    }
    // C'' = 0 leaves the centripetal terms: gamma = A_c u_c w_c^2 - A_p u_p w_p^2.
    const Eigen::Vector2d& wc = s.arm[2 * ji];
    const Eigen::Vector2d& wp = s.arm[2 * ji + 1];  // the ground: its point
    const int p = 3 * j.parent;
    const double omega_c = v[c + 2], omega_p = j.parent >= 0 ? v[p + 2] : 0.0;
    Eigen::Vector2d acc = wc * (omega_c * omega_c);
    if (j.parent >= 0) acc -= wp * (omega_p * omega_p);
    if (stabilised) {
      Eigen::Vector2d pos = Eigen::Vector2d(q[c], q[c + 1]) + wc - wp;
      Eigen::Vector2d vel = Eigen::Vector2d(v[c], v[c + 1]) + perp(wc) * omega_c;
      if (j.parent >= 0) {
        pos -= Eigen::Vector2d(q[p], q[p + 1]);
        vel -= Eigen::Vector2d(v[p], v[p + 1]) + perp(wp) * omega_p;
      }
      acc -= stab_.alpha * vel + stab_.beta * pos;
    }
    g[0] = acc.x(), g[1] = acc.y();
  }
}

Eigen::Matrix3d Multibody::coupling(int i, const Scratch& s) const {
  const Node& node = nodes_[i];
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();  // H_(joint, body)
  for (size_t k = 0; k < node.edge_offsets.size(); ++k) {
    const double* d = &s.jacobian[node.edge_offsets[k]];
    h.row(k) << d[0], d[1], d[2];
  }
  return node.joint ? h : Eigen::Matrix3d(h.transpose());
}

void Multibody::add_sleeve_mass(const Sleeve& sl, const Scratch& s, Eigen::Matrix3d& pivot) const {
  const double m = mass_[3 * sl.body];
  const Eigen::Vector2d pp = perp(s.arm[2 * sl.joint + 1]);
  const double mx = m * pp.x(), my = m * pp.y();
  pivot(0, 0) += m, pivot(1, 1) += m;
  pivot(0, 2) += mx, pivot(2, 0) += mx;
  pivot(1, 2) += my, pivot(2, 1) += my;
  pivot(2, 2) += mx * pp.x() + my * pp.y();
}

void Multibody::factor(Scratch& s) const {
  // Leaves to roots: D_i = H_ii - sum over children c of H_(c,i)^T J_c, J_i = D_i^-1 H_(i,p),
  // where the constant children's terms are in base_pivot_ already.
  for (int i : varying_)
    if (!pivot_fixed_[i]) s.pivot[i] = base_pivot_[i];
  for (const SleeveRun& run : sleeve_runs_) {
    if (!run.turning) continue;  // the others' masses are in base_pivot_
    Eigen::Matrix3d sum = s.pivot[run.parent];
    for (int k = run.first; k < run.end; ++k)
      if (sleeves_[k].turning) add_sleeve_mass(sleeves_[k], s, sum);
    s.pivot[run.parent] = sum;
  }
  for (int i : varying_) {
    if (!pivot_fixed_[i]) {
      const Eigen::Matrix3d inverse = s.pivot[i].inverse();
      s.pivot[i] = inverse;
    }
    const int p = nodes_[i].parent;
    if (p < 0 || factor_fixed(i)) continue;
    s.coupling[i] = coupling(i, s);
    s.factor[i].noalias() = (pivot_fixed_[i] ? fixed_pivot_[i] : s.pivot[i]) * s.coupling[i];
    s.pivot[p].noalias() -= s.coupling[i].transpose() * s.factor[i];
  }
}

void Multibody::solve(const double* q, const double* v, std::span<const DriverMotion> drivers,
                      const double* force, double* acceleration, double* lambda, Scratch& s) const {
  assert(static_cast<int>(drivers.size()) == driver_count_);
  jacobian(q, s);
  gammas(q, v, drivers, s);
  factor(s);
  // Right-hand side [F; gamma], per node.
  const int nb = bodies();
  for (int b = 0; b < nb; ++b)
    s.x[b] = Eigen::Vector3d(force[3 * b], force[3 * b + 1], force[3 * b + 2]);
  gamma_into_nodes(s);
  substitute(s);
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) acceleration[3 * b + k] = s.x[b][k];
  for (size_t r = 0; r < rows_.size(); ++r)
    lambda[r] = -s.x[row_slot_[r].node][row_slot_[r].k];  // x holds -lambda
}

void Multibody::gamma_into_nodes(Scratch& s) const {
  for (int i : padded_) s.x[i].setZero();
  for (size_t r = 0; r < rows_.size(); ++r) s.x[row_slot_[r].node][row_slot_[r].k] = s.gamma[r];
}

void Multibody::substitute(Scratch& s) const {
  auto pivot = [&](int i) -> const Eigen::Matrix3d& {
    return pivot_fixed_[i] ? fixed_pivot_[i] : s.pivot[i];
  };
  auto factor = [&](int i) -> const Eigen::Matrix3d& {
    return factor_fixed(i) ? fixed_factor_[i] : s.factor[i];
  };
  // A sleeve's rhs (F; gamma) in x[body], x[node]: P gets G^T (F_xy - m gamma).
  for (const SleeveRun& run : sleeve_runs_) {
    Eigen::Vector3d sum = s.x[run.parent];
    for (int k = run.first; k < run.end; ++k) {
      const Sleeve& sl = sleeves_[k];
      const double m = mass_[3 * sl.body];
      const Eigen::Vector3d& f = s.x[sl.body];
      const Eigen::Vector3d& gamma = s.x[sl.node];
      const double fx = f.x() - m * gamma.x(), fy = f.y() - m * gamma.y();
      const Eigen::Vector2d pp = perp(s.arm[2 * sl.joint + 1]);
      sum += Eigen::Vector3d(fx, fy, pp.x() * fx + pp.y() * fy);
    }
    s.x[run.parent] = sum;
  }
  for (int i : order_) {  // L y = b
    const int p = nodes_[i].parent;
    if (p >= 0) s.x[p].noalias() -= factor(i).transpose() * s.x[i];
  }
  for (auto it = order_.rbegin(); it != order_.rend(); ++it) {  // D L^T x = y
    const int i = *it;
    const Eigen::Vector3d y = s.x[i];
    s.x[i].noalias() = pivot(i) * y;
    const int p = nodes_[i].parent;
    if (p >= 0) s.x[i].noalias() -= factor(i) * s.x[p];
  }
  // The sleeves' accelerations, and -lambda, from their parents'.
  for (const Sleeve& sl : sleeves_) {
    const double m = mass_[3 * sl.body];
    Eigen::Vector3d& x = s.x[sl.body];
    Eigen::Vector3d& y = s.x[sl.node];
    Eigen::Vector2d a(y.x(), y.y());  // gamma
    if (sl.parent >= 0) {
      const Eigen::Vector3d& ap = s.x[sl.parent];
      a += Eigen::Vector2d(ap.x(), ap.y()) + perp(s.arm[2 * sl.joint + 1]) * ap.z();
    }
    y.x() = x.x() - m * a.x(), y.y() = x.y() - m * a.y();
    x = Eigen::Vector3d(a.x(), a.y(), x.z() / mass_[3 * sl.body + 2]);
  }
}

// The smallest mass-weighted correction dx with D dx = r: [M D^T; D 0][dx; mu] = [0; r],
// the factorisation of eq. 2's matrix at q (after jacobian()), r per row in s.gamma.
void Multibody::correct(double* x, Scratch& s) const {
  factor(s);
  const int nb = bodies();
  for (int b = 0; b < nb; ++b) s.x[b].setZero();
  gamma_into_nodes(s);
  substitute(s);
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) x[3 * b + k] += s.x[b][k];
}

void Multibody::project(double* q, double* v, std::span<const DriverMotion> drivers,
                        Scratch& s) const {
  assert(static_cast<int>(drivers.size()) == driver_count_);
  // Positions: one Gauss-Newton step on C(q, t) = 0 (C is a few 1e-12 after a step, so
  // the quadratic remainder is far below rounding).
  residual(q, drivers, s.gamma.data(), s);
  for (double& r : s.gamma) r = -r;
  jacobian(q, s);
  correct(q, s);
  // Velocities onto D v = C_t at the corrected positions (the driver's speed; 0 else).
  jacobian(q, s);
  for (size_t r = 0; r < rows_.size(); ++r) {
    const Row& row = rows_[r];
    double dv = 0.0;
    for (const Entry& e : row.entry) {
      if (e.body < 0) continue;
      const double* d = &s.jacobian[e.offset];
      dv += d[0] * v[3 * e.body] + d[1] * v[3 * e.body + 1] + d[2] * v[3 * e.body + 2];
    }
    const Joint& j = joints_[row.joint];
    const double target = j.kind == JointKind::driver ? drivers[driver_index_[row.joint]].speed : 0.0;
    s.gamma[r] = target - dv;
  }
  correct(v, s);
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
