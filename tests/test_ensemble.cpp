// Ensembles (MODEL.md §10): solver.perturbation moves wheel 1's starting angle by k ulps and
// so gives another trajectory of the chaotic model; a study's members are grouped by design
// point in s_<study>, checked here against statistics computed from v_<study> by the
// test's own code; cyclo compare finds a planted difference and none between members.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include "db/results.h"
#include "db/sqlite.h"
#include "db/statistics.h"
#include "engine/case.h"
#include "engine/model.h"
#include "engine/sha256.h"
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

class MembersTakeOtherTrajectories : public ::testing::TestWithParam<Precision> {};

INSTANTIATE_TEST_SUITE_P(Perturbation, MembersTakeOtherTrajectories,
                         ::testing::Values(Precision::double_, Precision::single),
                         [](const auto& info) {
                           return std::string(info.param == Precision::single ? "FloatState"
                                                                              : "DoubleState");
                         });

TEST_P(MembersTakeOtherTrajectories, InTheStatesPrecision) {
  std::set<std::string> fingerprints;
  std::set<double> ripple;
  for (int k = 0; k < 3; ++k) {
    Case c = short_case();
    c.solver.state_precision = GetParam();
    c.solver.perturbation = k;
    const SimulationResult r = simulate(*build_model(c));
    ASSERT_EQ(r.termination, Termination::completed) << k;
    fingerprints.insert(r.series_fingerprint);
    ripple.insert(*r.metric("torque_out_p2p"));
  }
  EXPECT_EQ(fingerprints.size(), 3u);
  EXPECT_EQ(ripple.size(), 3u);
}

// ---- s_<study> on synthetic values -------------------------------------------------------

const WriterDefinitions kThreeMetrics{{{"converged", 1, "Converged", "", ""},
                                       {"convergence_time", 1, "Convergence time", "s", ""},
                                       {"efficiency", 1, "Efficiency", "", ""}},
                                      {},
                                      {"test", "none", "nothing"}};

// Study "ens": damping 100 with four members (two diverged, without an efficiency) and
// damping 200 with two.
std::string synthetic_database(const TempDir& dir) {
  const std::string path = dir.file("s.db");
  ResultsDb db(path, Access::create, kThreeMetrics);
  const StudyRecord s{"ens",
                      "",
                      "study: ens\n",
                      "[]",
                      "case\n",
                      sha256_hex("ens"),
                      {"contact.damping", "solver.perturbation"},
                      "{}"};
  struct Member {
    double damping;
    int k;
    bool diverged;
    double time;
    std::optional<double> efficiency;
  };
  const Member members[] = {{100, 0, false, 0.5, 0.9},     {100, 1, true, 0.1, std::nullopt},
                            {100, 2, false, 0.5, 0.8},     {100, 3, true, 0.3, std::nullopt},
                            {200, 0, false, 0.5, 1e9 + 4}, {200, 1, false, 0.5, 1e9 + 16}};
  std::vector<JobLink> links;
  for (int i = 0; i < 6; ++i)
    links.push_back({i,
                     sha256_hex(std::to_string(i)),
                     "{}",
                     {{"contact.damping", fmt::format("{}", members[i].damping)},
                      {"solver.perturbation", std::to_string(members[i].k)}}});
  db.link_jobs(db.put_study(s, false), links, s.base_json);
  for (int i = 0; i < 6; ++i) {
    JobResult r;
    r.id = links[i].id;
    r.status = members[i].diverged ? JobStatus::diverged : JobStatus::done;
    r.metrics = {{"converged", 1, members[i].diverged ? 0.0 : 1.0},
                 {"convergence_time", 1, members[i].time},
                 {"efficiency", 1, members[i].efficiency}};
    db.store(r, Provenance{}, Holder{});
  }
  return path;
}

TEST(StatisticsView, CountsMembersAndLeavesOutNulls) {
  TempDir dir;
  sql::Connection c(synthetic_database(dir), sql::Open::read_only);
  auto q = c.prepare(
      "SELECT contact_damping, members, done, diverged, efficiency_n, efficiency_mean, "
      "efficiency_std, efficiency_min, efficiency_max, efficiency_ci95, convergence_time_q1, "
      "convergence_time_median, convergence_time_q3, converged_share FROM s_ens");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.real(0), 100);
  EXPECT_EQ(q.integer(1), 4);
  EXPECT_EQ(q.integer(2), 2);
  EXPECT_EQ(q.integer(3), 2);
  EXPECT_EQ(q.integer(4), 2);  // the diverged members have no efficiency
  EXPECT_NEAR(q.real(5), 0.85, 1e-15);
  EXPECT_NEAR(q.real(6), std::sqrt(0.005), 1e-15);
  EXPECT_EQ(q.real(7), 0.8);
  EXPECT_EQ(q.real(8), 0.9);
  // t(0.975, 1) = tan(0.475 pi).
  EXPECT_NEAR(q.real(9) / (std::tan(0.475 * M_PI) * std::sqrt(0.005) / std::sqrt(2.0)), 1, 1e-12);
  // Convergence times 0.1, 0.3, 0.5, 0.5: positions 0.75, 1.5, 2.25 (numpy's linear).
  EXPECT_NEAR(q.real(10), 0.25, 1e-15);
  EXPECT_NEAR(q.real(11), 0.4, 1e-15);
  EXPECT_NEAR(q.real(12), 0.5, 1e-15);
  EXPECT_EQ(q.real(13), 0.5);
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.real(0), 200);
  EXPECT_EQ(q.integer(1), 2);
  // 1e9 + {4, 16}: the spread survives the offset (two-pass), std = 12 / sqrt(2).
  EXPECT_EQ(q.real(5), 1e9 + 10);
  EXPECT_NEAR(q.real(6), 12 / std::sqrt(2.0), 1e-6);
  EXPECT_EQ(q.real(11), 0.5);
  EXPECT_FALSE(q.step());
}

// ---- a real study -------------------------------------------------------------------------

// Friction mu 0.02 and 0.2 (efficiency about 0.985 and 0.977 over the window, members
// scattered by about 2e-5 and 1e-3), 3 members each; and the design point mu 0.02 again as
// members 3..5 in a second study.
class EnsembleStudy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const std::string cases = dir_->file("cases");
    std::filesystem::create_directories(cases);
    std::filesystem::copy_file(std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml",
                               cases + "/paper.yaml");
    const char* common =
        "case: cases/paper.yaml\n"
        "set: {solver.t_end: 0.05, metrics.window: [0.025, 0.05], profile.points: 1000}\n";
    std::ofstream(dir_->file("mu.yaml"))
        << "study: mu\n"
        << common
        << "sweep:\n  - grid: {contact.friction.mu: [0.02, 0.2]}\nensemble: {members: 3}\n";
    std::ofstream(dir_->file("later.yaml"))
        << "study: later\n"
        << common
        << "sweep:\n  - grid: {contact.friction.mu: [0.02]}\nensemble: {members: 3, first: 3}\n";
    std::ofstream(dir_->file("grid.yaml"))
        << "study: grid\n"
        << common
        << "sweep:\n  - grid: {contact.friction.mu: [0.02, 0.2], contact.damping: [300, 200]}\n"
           "ensemble: {members: 3}\n";
    db_ = dir_->file("r.db");
    for (const char* s : {"mu.yaml", "later.yaml", "grid.yaml"}) {
      const auto r = run_cyclo(fmt::format("run {} --db {} -j 2", dir_->file(s), db_));
      ASSERT_EQ(r.code, 0) << r.out;
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static TempDir* dir_;
  static std::string db_;
};
TempDir* EnsembleStudy::dir_ = nullptr;
std::string EnsembleStudy::db_;

TEST_F(EnsembleStudy, StatisticsViewAgreesWithTheJobsView) {
  sql::Connection c(db_, sql::Open::read_only);
  // The members' values from v_mu, by design point.
  std::vector<std::string> metrics;
  std::map<double, std::map<std::string, std::vector<double>>> values;
  std::map<double, int> members;
  {
    auto v = c.prepare("SELECT * FROM v_mu");
    for (int col = 0; col < v.columns(); ++col) {
      const std::string n = v.column_name(col);
      if (n != "idx" && n != "job" && n != "status" && n != "contact_friction_mu" &&
          n != "solver_perturbation" && n != "stale_metrics")
        metrics.push_back(n);
    }
    while (v.step()) {
      const double mu = v.real(3);
      ++members[mu];
      for (int col = 0; col < v.columns(); ++col)
        if (!v.is_null(col)) values[mu][v.column_name(col)].push_back(v.real(col));
    }
  }
  ASSERT_EQ(members.size(), 2u);
  ASSERT_GT(metrics.size(), 20u);
  // t(0.975, 2) in closed form: (2p - 1) / sqrt(2 p (1 - p)).
  const double t = 0.95 / std::sqrt(2 * 0.975 * 0.025);
  auto s = c.prepare("SELECT * FROM s_mu ORDER BY contact_friction_mu");
  std::map<std::string, int> col;
  for (int i = 0; i < s.columns(); ++i) col[s.column_name(i)] = i;
  int rows = 0, compared = 0;
  while (s.step()) {
    const double mu = s.real(col.at("contact_friction_mu"));
    ASSERT_EQ(s.integer(col.at("members")), 3);
    EXPECT_EQ(s.integer(col.at("done")), 3);
    EXPECT_EQ(s.integer(col.at("diverged")), 0);
    for (const auto& m : metrics) {
      const std::vector<double>& x = values[mu][m];
      EXPECT_EQ(s.integer(col.at(m + "_n")), static_cast<long long>(x.size())) << m;
      if (x.size() != 3) continue;
      double mean = (x[0] + x[1] + x[2]) / 3, squares = 0;
      for (double v : x) squares += (v - mean) * (v - mean);
      const double sd = std::sqrt(squares / 2);
      auto close = [](double a, double b) {
        return a == b || std::fabs(a - b) <= 1e-12 * std::fabs(b);
      };
      EXPECT_TRUE(close(s.real(col.at(m + "_mean")), mean)) << m << " at mu " << mu;
      EXPECT_TRUE(close(s.real(col.at(m + "_std")), sd)) << m << " at mu " << mu;
      EXPECT_EQ(s.real(col.at(m + "_min")), *std::min_element(x.begin(), x.end())) << m;
      EXPECT_EQ(s.real(col.at(m + "_max")), *std::max_element(x.begin(), x.end())) << m;
      EXPECT_TRUE(close(s.real(col.at(m + "_ci95")), t * sd / std::sqrt(3.0))) << m;
      ++compared;
    }
    EXPECT_EQ(s.real(col.at("convergence_time_median")), 0.05);
    EXPECT_EQ(s.real(col.at("converged_share")), 1);
    ++rows;
  }
  EXPECT_EQ(rows, 2);
  EXPECT_GT(compared, 40);
  // The members do scatter: the ripple of mu 0.2 has a spread.
  EXPECT_GT(values[0.2]["torque_out_p2p"].size(), 0u);
}

TEST_F(EnsembleStudy, ExportStatsWritesTheView) {
  const auto r = run_cyclo(fmt::format("export --db {} --study mu --stats", db_));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("contact_friction_mu,members,done,diverged,converged_n,converged_mean,", 0),
            0u)
      << r.out.substr(0, 200);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3);
  const auto none = run_cyclo(fmt::format("export --db {} --study nothing --stats", db_));
  EXPECT_EQ(none.code, 2);
  // A study without members has no statistics view: refused, saying why. (Its one job is
  // member 0 of mu's first design point, stored in the copy: nothing runs.)
  const std::string copy = dir_->file("plain.db"), plain = dir_->file("plain.yaml");
  std::filesystem::copy_file(db_, copy, std::filesystem::copy_options::overwrite_existing);
  std::ofstream(plain) << "study: plain\ncase: cases/paper.yaml\n"
                       << "set: {solver.t_end: 0.05, metrics.window: [0.025, 0.05], "
                          "profile.points: 1000}\n"
                       << "sweep:\n  - grid: {contact.friction.mu: [0.02]}\n";
  ASSERT_EQ(run_cyclo(fmt::format("run {} --db {}", plain, copy)).code, 0);
  const auto bare = run_cyclo(fmt::format("export --db {} --study plain --stats", copy));
  EXPECT_EQ(bare.code, 2);
  EXPECT_NE(bare.out.find("study 'plain' has no members, so no statistics view"),
            std::string::npos)
      << bare.out;
}

TEST_F(EnsembleStudy, CompareFindsThePlantedDifference) {
  const auto r = run_cyclo(fmt::format("compare --db {} --study mu --by contact.friction.mu", db_));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("DIFFERENT:"), std::string::npos) << r.out;
  // The dissipated energy's row: significant (friction's dissipation grows with mu, about
  // 20 times here, far beyond the members' scatter; the efficiency's difference, 0.009 against
  // a scatter of 1e-4 to 1e-3 depending on the members' trajectories, is not always
  // significant over 28 tests with 3 members each).
  const size_t row = r.out.find("contact.friction.mu 0.02 vs 0.2");
  ASSERT_NE(row, std::string::npos) << r.out;
  const size_t eff = r.out.find(" energy_dissipated_peak ");
  ASSERT_NE(eff, std::string::npos) << r.out;
  EXPECT_NE(r.out.substr(eff, r.out.find('\n', eff) - eff).find("significant"), std::string::npos)
      << r.out;
}

TEST_F(EnsembleStudy, CompareFindsNoDifferenceBetweenMembersOfOnePoint) {
  // Members 0..2 against 3..5 of mu 0.02: the same distribution. With Holm's correction the
  // chance of any false alarm in this call is at most 5%; the members are fixed, so the
  // outcome is too.
  const auto r = run_cyclo(fmt::format("compare --db {} --study mu --study later --all", db_));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("NO SIGNIFICANT DIFFERENCE: 0 of"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("contact.friction.mu=0.02"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" efficiency "), std::string::npos) << r.out;
}

TEST_F(EnsembleStudy, CompareRefusesWhatItCannotCompare) {
  EXPECT_EQ(run_cyclo(fmt::format("compare --db {} --study mu", db_)).code, 2);
  const auto key = run_cyclo(fmt::format("compare --db {} --study mu --by contact.damping", db_));
  EXPECT_EQ(key.code, 2);
  EXPECT_NE(key.out.find("does not sweep contact.damping"), std::string::npos) << key.out;
  EXPECT_EQ(run_cyclo(fmt::format("compare --db {} --study nope --by contact.damping", db_)).code,
            2);
}

// --a/--b name design points that differ in several keys (as the paper's two models do);
// the test of a pair is the one --by makes of the same two points, and --metrics keeps
// Holm's family to the metrics named.
TEST_F(EnsembleStudy, CompareNamedDesignPointsTestsThemAsByDoes) {
  const std::string metric = "energy_dissipated_peak";
  const auto named = run_cyclo(fmt::format(
      "compare --db {} --study grid --a 'contact.friction.mu=0.02, contact.damping=300' --b "
      "contact.friction.mu=0.2,contact.damping=300 --a contact.damping=300,contact.friction.mu=0.02 "
      "--b contact.damping=200,contact.friction.mu=0.2 --metrics {} --all",
      db_, metric));
  ASSERT_EQ(named.code, 0) << named.out;
  EXPECT_NE(named.out.find("DIFFERENT: 2 of 2 metric differences over 2 pairs"), std::string::npos)
      << named.out;
  const auto by = run_cyclo(fmt::format(
      "compare --db {} --study grid --by contact.friction.mu --metrics {} --all", db_, metric));
  ASSERT_EQ(by.code, 0) << by.out;
  // A row's numbers after its pair's name: means, difference and p (the verdict depends on
  // the family's size only through Holm, and both calls hold two tests).
  auto numbers = [&](const std::string& out, const std::string& pair) {
    const size_t at = out.find(pair);
    EXPECT_NE(at, std::string::npos) << pair << "\n" << out;
    if (at == std::string::npos) return std::string();
    const size_t m = out.find(metric, at);
    return out.substr(m, out.find('\n', m) - m);
  };
  EXPECT_EQ(numbers(named.out, "contact.friction.mu=0.02, contact.damping=300 vs "
                               "contact.friction.mu=0.2,contact.damping=300"),
            numbers(by.out, "contact.friction.mu 0.02 vs 0.2, contact.damping=300"));
  EXPECT_EQ(std::count(named.out.begin(), named.out.end(), '\n'), 4) << named.out;  // 2 rows

  auto refused = [&](const std::string& args, const std::string& why) {
    const auto r = run_cyclo(fmt::format("compare --db {} --study grid {}", db_, args));
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(why), std::string::npos) << args << "\n" << r.out;
  };
  refused("--a contact.damping=300,contact.friction.mu=0.02",
          "give each --a with its --b (got 1 --a and 0 --b)");
  refused("--a contact.damping=300 --b contact.damping=200",
          "--a 'contact.damping=300': 2 design points of study 'grid' have these values (they "
          "differ in contact.friction.mu): name one");
  refused("--a contact.damping=250,contact.friction.mu=0.02 --b contact.damping=200,contact.friction.mu=0.2",
          "--a 'contact.damping=250,contact.friction.mu=0.02': no design point of study 'grid' "
          "has these values");
  refused("--a solver.dt=1e-5 --b contact.damping=200",
          "--a 'solver.dt=1e-5': study 'grid' does not sweep solver.dt (its design points "
          "differ in: contact.friction.mu, contact.damping)");
  refused("--a contact.damping --b contact.damping=200",
          "--a 'contact.damping': expected key=value[,key=value...], got 'contact.damping'");
  refused("--a contact.damping=300,contact.friction.mu=0.02 --b contact.damping=200,contact.friction.mu=0.2 --by contact.damping",
          "give --by KEY or pairs of --a and --b, not both");
  refused("--by contact.damping --metrics efficiency,torque_ripple",
          "--metrics: no metric torque_ripple in study 'grid'");
}

// repro --golden --statistical against a golden file of the study mu: a build passes
// against its own file, fails when one mean is moved by 10 standard deviations, and passes
// that again with a margin in the tolerances file.
TEST_F(EnsembleStudy, StatisticalReproPassesItsOwnGoldenFileAndFailsAShiftedMean) {
  const std::string golden = dir_->file("golden.csv");
  std::ofstream(golden) << "# study: mu.yaml\njob,index,quantity,value\n";
  ASSERT_EQ(run_cyclo(fmt::format("repro --golden {} --update -j 2", golden)).code, 0);
  std::string text = test::read_text(golden);
  ASSERT_NE(text.find("ensemble,1,efficiency.mean,"), std::string::npos) << text.substr(0, 500);
  const auto same = run_cyclo(fmt::format("repro --golden {} --statistical -j 2", golden));
  EXPECT_EQ(same.code, 0) << same.out;
  EXPECT_NE(same.out.find("repro --statistical: EQUIVALENT"), std::string::npos) << same.out;

  // Point 1 (mu 0.2): its efficiency mean 10 standard deviations higher.
  auto value_of = [&](const std::string& quantity) {
    const std::string row = "ensemble,1," + quantity + ",";
    const size_t at = text.find(row) + row.size();
    return std::make_pair(at, text.substr(at, text.find('\n', at) - at));
  };
  const double std_dev = std::stod(value_of("efficiency.std").second);
  const auto [at, mean] = value_of("efficiency.mean");
  ASSERT_GT(std_dev, 0);
  text.replace(at, mean.size(), fmt::format("{}", std::stod(mean) + 10 * std_dev));
  std::ofstream(golden) << text;
  const auto moved = run_cyclo(fmt::format("repro --golden {} --statistical -j 2", golden));
  EXPECT_EQ(moved.code, 1) << moved.out;
  EXPECT_NE(moved.out.find("NOT EQUIVALENT — 1 of"), std::string::npos) << moved.out;
  EXPECT_NE(moved.out.find(" efficiency "), std::string::npos) << moved.out;

  const std::string margins = dir_->file("margins.yaml");
  // A margin of 20 standard deviations takes the shift of 10 (the 90% interval of the
  // difference of 3 against 3 members is about +-1.7 standard deviations wide).
  std::ofstream(margins) << fmt::format("efficiency: {{margin: {}}}\n", 20 * std_dev);
  const auto wider = run_cyclo(
      fmt::format("repro --golden {} --statistical --tolerances {} -j 2", golden, margins));
  EXPECT_EQ(wider.code, 0) << wider.out;
}

}  // namespace
}  // namespace cyclo
