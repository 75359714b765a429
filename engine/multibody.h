// Planar multibody equations of motion, eq. 2 of the paper:
//
//     [M  -D^T] [a     ]   [F    ]
//     [D   0  ] [lambda] = [gamma]
//
// Design note. Bodies have coordinates (x, y, theta); M is diagonal; each joint adds one
// or two rows to the Jacobian D touching at most two bodies, so D is sparse. The bodies fall
// into independent groups (connected by joints, not through the ground): in the gearbox
// each external sleeve alone, the input group (shaft and both wheels) and the output group
// (shaft and the internal sleeves). Per group, the Schur complement
// S = D M^-1 D^T (at most 18 x 18 here) is assembled from a list of the row pairs that
// share a body, found once at build, and factored by a small dense Cholesky in preallocated
// storage (written out: Eigen's LLT costs more in overhead than in arithmetic at 2 x 2); then lambda = S^-1 (gamma - D M^-1 F) and a = M^-1 (F + D^T lambda). No
// allocation per solve, and no dense LU of the whole 141 x 141 matrix.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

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
  Multibody(std::vector<BodyInertia> bodies, std::vector<Joint> joints, Stabilisation stab = {});

  int bodies() const { return static_cast<int>(inverse_mass_.size() / 3); }
  int coordinates() const { return static_cast<int>(inverse_mass_.size()); }
  int constraints() const { return static_cast<int>(rows_.size()); }
  // First row of joint j in lambda and in residual().
  int joint_row(int j) const { return joint_row_[j]; }
  int driver_count() const { return driver_count_; }

  // Per-solve storage, sized once.
  struct Scratch {
    explicit Scratch(const Multibody& mb);
    Eigen::VectorXd minv_f;                 // (coordinates) M^-1 F
    using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    std::vector<RowMatrix> schur;           // per group (rows x rows), lower triangle used
    std::vector<Eigen::VectorXd> rhs;       // per group (rows)
    std::vector<double> jacobian;           // (constraints x 2 x 3) entries of D
    std::vector<Eigen::Vector2d> arm;       // (joints x 2) child, parent A u [m]
    std::vector<double> rotation;           // (bodies x 2) cos, sin of rotating bodies
    Eigen::VectorXd generalised;            // (coordinates) F + D^T lambda
  };

  // Accelerations a (coordinates) and multipliers lambda (constraints) at positions q and
  // velocities v (coordinates), applied forces F (coordinates: Fx, Fy, torque per body),
  // one DriverMotion per driver joint in joint order. D^T lambda is the generalised
  // constraint force on the bodies: for a driver row, the torque it applies.
  void solve(const double* q, const double* v, std::span<const DriverMotion> drivers,
             const double* force, double* acceleration, double* lambda, Scratch& s) const;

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
    int group;
    int local;      // row index within its group
    Entry entry[2];
  };
  struct Pair {     // two rows of a group sharing a body: one term of S
    int group, r, c;
    int entry_r, entry_c;  // offsets into jacobian
    int body;
  };
  struct Group {
    std::vector<int> rows;  // global row indices
  };

  void rotations(const double* q, Scratch& s) const;
  Eigen::Vector2d arm(const Scratch& s, int body, const Eigen::Vector2d& u) const;
  void jacobian(const double* q, Scratch& s) const;
  // gamma with stabilisation, for every row.
  double gamma(int row, const double* q, const double* v, std::span<const DriverMotion> d,
               const Scratch& s) const;

  std::vector<Joint> joints_;
  std::vector<double> inverse_mass_;  // (coordinates) 1/m, 1/m, 1/I per body
  std::vector<int> joint_row_;        // (joints)
  std::vector<int> driver_index_;     // (joints) index into drivers, -1 for revolutes
  std::vector<Row> rows_;
  std::vector<Pair> pairs_;
  std::vector<Group> groups_;
  std::vector<std::vector<int>> body_rows_;  // (bodies) rows touching each body
  std::vector<int> rotating_;                // bodies carrying an off-centre joint point
  int driver_count_ = 0;
  Stabilisation stab_;
};

}  // namespace cyclo
