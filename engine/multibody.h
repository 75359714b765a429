// Planar multibody equations of motion, eq. 2 of the paper:
//
//     [M  -D^T] [a     ]   [F    ]
//     [D   0  ] [lambda] = [gamma]
//
// Design note. Bodies have coordinates (x, y, theta); M is diagonal; each joint adds one
// or two rows to the Jacobian D touching at most two bodies, so D is sparse. Eq. 2 is
// solved in the symmetric form [M D^T; D 0][a; -lambda] = [F; gamma] by Baraff's
// linear-time elimination ("Linear-time dynamics using Lagrange multipliers", 1996): the
// bodies and the joints are the nodes of a graph that is a forest here (each external
// sleeve alone, the input group: shaft and both wheels, the output group: shaft and the
// internal sleeves); eliminating every tree from its leaves to its root causes no fill-in,
// so the work is a few 3 x 3 block operations per node. A body's ground joints (revolute
// to ground, driver) form one node, the root of its tree. The structure is found once at
// build, and so is every block and factor that does not depend on the state (M, the D
// entries of arms of zero, and what follows from them alone): a solve factors only what
// turns with a body, and allocates nothing. A sleeve (a body without children on one
// revolute joint at its centre: every sleeve, and the wheels on their cams) is eliminated
// in closed form outside the trees (multibody.cpp), which leaves the shafts and their
// ground nodes: four 3 x 3 inverses per solve in the paper case.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

namespace cyclo {

struct BodyInertia {
  double mass;     // [kg]
  double inertia;  // [kg m^2] about the centre
};

enum class JointKind {
  revolute,  // child point coincides with parent point (2 rows)
  driver,    // child angle follows a prescribed motion (1 row)
};

struct Joint {
  JointKind kind = JointKind::revolute;
  int parent = -1;  // body index, -1 = ground (revolute only)
  int child = 0;    // body index
  Eigen::Vector2d parent_point = Eigen::Vector2d::Zero();  // parent frame (ground: global) [m]
  Eigen::Vector2d child_point = Eigen::Vector2d::Zero();   // child frame [m]
};

// A driver's prescribed angle and its derivatives at the current time.
struct DriverMotion {
  double angle = 0.0;         // [rad]
  double speed = 0.0;         // [rad/s]
  double acceleration = 0.0;  // [rad/s^2]
};

// Baumgarte stabilisation: gamma - alpha C' - beta C (0, 0 = off).
struct Stabilisation {
  double alpha = 0.0;  // [1/s]
  double beta = 0.0;   // [1/s^2]
};

class Multibody {
 public:
  // Throws std::invalid_argument for a closed loop (through the ground or between bodies)
  // or more than three ground rows on one body.
  Multibody(std::vector<BodyInertia> bodies, std::vector<Joint> joints, Stabilisation stab = {});

  int bodies() const { return static_cast<int>(mass_.size() / 3); }
  int coordinates() const { return static_cast<int>(mass_.size()); }
  int constraints() const { return static_cast<int>(rows_.size()); }
  // (coordinates) m, m, I per body [kg, kg, kg m^2].
  std::span<const double> masses() const { return mass_; }
  // First row of joint j in lambda and in residual().
  int joint_row(int j) const { return joint_row_[j]; }
  int driver_count() const { return driver_count_; }
  // As built (tests assemble eq. 2 densely from them).
  const std::vector<Joint>& joints() const { return joints_; }
  Stabilisation stabilisation() const { return stab_; }

  // Per-solve storage, sized once.
  struct Scratch {
    explicit Scratch(const Multibody& mb);
    std::vector<double> jacobian;      // (constraints x 2 x 3) entries of D
    std::vector<Eigen::Vector2d> arm;  // (joints x 2) child, parent A u [m]
    std::vector<double> rotation;      // (bodies x 2) cos, sin of rotating bodies
    std::vector<double> angle;         // (bodies) the angle of rotation, NaN before the first
    // Per node of the elimination, 3 x 3 blocks (joint nodes padded).
    std::vector<Eigen::Matrix3d> pivot;     // D_i, then its inverse
    std::vector<Eigen::Matrix3d> coupling;  // H_(i, parent)
    std::vector<Eigen::Matrix3d> factor;    // J_i = D_i^-1 H_(i, parent)
    std::vector<Eigen::Vector3d> x;         // right-hand side, then solution
    std::vector<double> gamma;              // (constraints) right-hand side of D a = gamma
  };

  // Accelerations a (coordinates) and multipliers lambda (constraints) at positions q and
  // velocities v (coordinates), applied forces F (coordinates: Fx, Fy, torque per body),
  // one DriverMotion per driver joint in joint order. D^T lambda is the generalised
  // constraint force on the bodies: for a driver row, the torque it applies.
  void solve(const double* q, const double* v, std::span<const DriverMotion> drivers,
             const double* force, double* acceleration, double* lambda, Scratch& s) const;

  // Drift control (MODEL.md §10): q moved onto C(q, t) = 0 and v onto D v = C_t, each by
  // the smallest correction in the kinetic-energy metric (M).
  void project(double* q, double* v, std::span<const DriverMotion> drivers, Scratch& s) const;

  // Position residuals C(q, t) (constraints): revolute [m], driver [rad].
  void residual(const double* q, std::span<const DriverMotion> drivers, double* out,
                Scratch& s) const;

 private:
  struct Entry {
    int body;    // -1: no body
    int offset;  // into Scratch::jacobian: 3 coefficients (x, y, theta)
  };
  struct Row {
    int joint;
    int component;  // 0 or 1 of a revolute (x, y), 0 of a driver
    Entry entry[2];
  };
  // A node of the elimination: a body (node index = body index) or a set of joint rows
  // (at most 3). Its edge to the parent joins a joint node and a body.
  struct Node {
    int parent = -1;  // node index, -1 for a root
    bool joint = false;
    std::vector<int> rows;          // joint node: its rows
    std::vector<int> edge_offsets;  // per row of the edge's joint node: its D entry on the
                                    // edge's body (offset into Scratch::jacobian)
  };

  // A body eliminated in closed form (multibody.cpp).
  struct Sleeve {
    int body, node;  // its body and its joint's node
    int parent;      // body, -1 = ground
    int joint;
    bool turning;    // its point on the parent turns with it
  };

  void rotations(const double* q, Scratch& s) const;
  Eigen::Vector2d arm(const Scratch& s, int body, const Eigen::Vector2d& u) const;
  // D entries and arms of the joints that turn with a body (after rotations()); the
  // others are set once, by Scratch's constructor.
  void jacobian(const double* q, Scratch& s) const;
  void joint_jacobian(int joint, Scratch& s) const;
  // gamma of every row, with stabilisation (after jacobian()).
  void gammas(const double* q, const double* v, std::span<const DriverMotion> d, Scratch& s) const;
  // The varying blocks and their factorisation (after jacobian()).
  void factor(Scratch& s) const;
  // Adds a sleeve's m G^T G to its parent's pivot (after jacobian()).
  void add_sleeve_mass(const Sleeve& sl, const Scratch& s, Eigen::Matrix3d& pivot) const;
  // H_(i, parent) from the D entries in s.jacobian.
  Eigen::Matrix3d coupling(int i, const Scratch& s) const;
  bool factor_fixed(int i) const { return pivot_fixed_[i] && coupling_fixed_[i]; }
  // s.gamma into the joint nodes' s.x, the tree's padding 0 (a sleeve's is never read).
  void gamma_into_nodes(Scratch& s) const;
  // Solves the factored system for the right-hand side in s.x (per node), in place.
  void substitute(Scratch& s) const;
  // Adds to x (coordinates) the correction of project() for the row targets in s.gamma.
  void correct(double* x, Scratch& s) const;

  std::vector<Joint> joints_;
  std::vector<double> mass_;       // (coordinates) m, m, I per body
  std::vector<int> joint_row_;     // (joints)
  std::vector<int> driver_index_;  // (joints) index into drivers, -1 for revolutes
  std::vector<Row> rows_;
  std::vector<int> rotating_;  // bodies carrying an off-centre joint point
  std::vector<int> turning_joints_;  // revolutes with an off-centre point on a body
  std::vector<Node> nodes_;    // bodies first, then joint nodes
  std::vector<int> order_;     // elimination order: every node before its parent
  // What does not depend on the state is set up once, here: a block H_(i, parent) whose D
  // entries do not turn with a body (an arm of zero), and a pivot D_i whose children's
  // blocks and factors (and sleeves' masses) are all constant.
  std::vector<char> coupling_fixed_;         // (nodes) H_(i, parent) constant
  std::vector<char> pivot_fixed_;            // (nodes) D_i, so D_i^-1, constant
  std::vector<Eigen::Matrix3d> base_pivot_;  // (nodes) H_ii minus the constant children's terms
  std::vector<Eigen::Matrix3d> fixed_pivot_;   // (nodes) D_i^-1 where pivot_fixed_
  std::vector<Eigen::Matrix3d> fixed_factor_;  // (nodes) J_i where pivot and coupling fixed
  std::vector<int> varying_;  // nodes whose pivot or factor varies, in elimination order
  std::vector<Sleeve> sleeves_;  // eliminated in closed form, not in order_
  // Consecutive sleeves of one parent body: their terms are summed in a local, in sleeve
  // order (a sum through the scratch would wait on a store at every term).
  struct SleeveRun {
    int parent, first, end;  // sleeves_[first, end)
    bool turning;            // one of them turns with the parent
  };
  std::vector<SleeveRun> sleeve_runs_;
  struct Slot {
    int node, k;
  };
  std::vector<Slot> row_slot_;  // (constraints) where a row sits in its joint node's x
  std::vector<int> padded_;     // joint nodes of the tree with fewer than 3 rows
  int driver_count_ = 0;
  Stabilisation stab_;
};

}  // namespace cyclo
