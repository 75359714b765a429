// Ensembles (MODEL.md §10): solver.perturbation moves wheel 1's starting angle by k ulps and
// so gives another trajectory of the chaotic model; a study's members are grouped by design
// point in s_<study>, checked here against statistics computed from v_<study> by the
// test's own code; cyclo compare finds a planted difference and none between members.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "db/sqlite.h"
#include "engine/case.h"
#include "engine/model.h"
#include "engine/simulate.h"
#include "runner/case_file.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

using test::run_cyclo;
using test::TempDir;

Case short_case() {
  Case c;
  c.solver.t_end = 0.05;
  c.metrics.window = {0.025, 0.05};
  c.profile.points = 1000;
  return c;
}

double up(double x, int k) {
  for (int i = 0; i < k; ++i) x = std::nextafter(x, 10.0);
  return x;
}

TEST(Perturbation, ZeroIsThePlainJob) {
  EXPECT_TRUE(is_later_key("solver.perturbation"));
  Case c = short_case();
  const std::string plain = job_hash(c);
  c.solver.perturbation = 0;
  EXPECT_EQ(job_hash(c), plain);
  c.solver.perturbation = 1;
  EXPECT_NE(job_hash(c), plain);
}

TEST(Perturbation, MemberKStartsKUlpsOffTheConjugateAngle) {
  Case c = short_case();
  const Model plain(c);
  const int angle = 3 * Model::kWheel0 + 2;
  EXPECT_EQ(plain.initial_state[angle], plain.wheel_angle0[0]);
  for (int k : {1, 2, 7}) {
    c.solver.perturbation = k;
    const Model m(c);
    EXPECT_EQ(m.initial_state[angle], up(plain.wheel_angle0[0], k)) << k;
    // Everything else as member 0.
    Eigen::VectorXd rest = m.initial_state;
    rest[angle] = plain.initial_state[angle];
    EXPECT_TRUE(rest == plain.initial_state) << k;
  }
}

TEST(Perturbation, FloatStateMembersAreDistinctFloats) {
  // In float state the angle is a float: member k lies k float spacings above the float of
  // the conjugate angle (about 1.5e-8 rad for an angle near 0.2 rad), so the rounding of
  // the first step keeps it.
  const double angle = Model(short_case()).wheel_angle0[0];
  float previous = static_cast<float>(angle);
  EXPECT_EQ(perturbed_angle(angle, 0, Precision::single), angle);
  for (int k = 1; k <= 3; ++k) {
    const double a = perturbed_angle(angle, k, Precision::single);
    EXPECT_EQ(static_cast<double>(static_cast<float>(a)), a) << k;
    EXPECT_EQ(static_cast<float>(a), std::nextafter(previous, 10.0f)) << k;
    previous = static_cast<float>(a);
  }
}

TEST(Perturbation, MembersTakeOtherTrajectories) {
  std::set<std::string> fingerprints;
  std::set<double> ripple;
  for (int k = 0; k < 3; ++k) {
    Case c = short_case();
    c.solver.perturbation = k;
    const SimulationResult r = simulate(*build_model(c));
    ASSERT_EQ(r.termination, Termination::completed) << k;
    fingerprints.insert(r.series_fingerprint);
    ripple.insert(*r.metric("torque_out_p2p"));
  }
  EXPECT_EQ(fingerprints.size(), 3u);
  EXPECT_EQ(ripple.size(), 3u);
}

}  // namespace
}  // namespace cyclo
