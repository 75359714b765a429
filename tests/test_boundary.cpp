// Boundary studies (runner/boundary.h): the bisection against criteria of known threshold,
// the bound on its evaluations, resume, thread counts and bad blocks — the search alone,
// then end to end through the cyclo command on real database files.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "db/sqlite.h"
#include "runner/boundary.h"
#include "runner/errors.h"
#include "tests/command.h"

namespace fs = std::filesystem;
using namespace cyclo;

namespace {

// The bound: 2 + ceil(log2(range / tol)), range and tol in the search's scale
// (computed here with libm, independently of the search's own bisection count).
int bound(double low, double high, double tol, bool log) {
  const double range = log ? std::log(high / low) : high - low;
  const double t = log ? std::log1p(tol) : tol;
  return 2 + static_cast<int>(std::ceil(std::log2(range / t)));
}

BoundarySpec spec(double low, double high, double tol, bool log) {
  BoundarySpec s;
  s.key = key_index("failure.penetration");
  s.low = low, s.high = high, s.tol = tol, s.log = log;
  s.metric = "converged";
  return s;
}

// Runs a search on the criterion "x >= threshold" (the value of `converged` a run with
// failure.penetration = x gives when its peak penetration is `threshold`).
BoundarySearch search_step(const BoundarySpec& s, double threshold) {
  BoundarySearch b(s);
  for (int guard = 0; !b.finished() && guard < 100; ++guard)
    b.record({b.next().at(0) >= threshold ? 1.0 : 0.0});
  return b;
}

}  // namespace

TEST(BoundarySearch, BracketsAKnownThresholdWithinTolInTheBoundedNumberOfEvaluations) {
  for (const bool log : {false, true})
    for (const double tol : {0.3, 0.01, 1e-4})
      for (const double threshold : {1.01e-6, 3.3e-6, 7.1872044964498005e-06, 9.99e-5}) {
        const BoundarySpec s = spec(1e-6, 1e-4, log ? tol : tol * 1e-4, log);
        const BoundarySearch b = search_step(s, threshold);
        SCOPED_TRACE(fmt::format("log {} tol {} threshold {}", log, s.tol, threshold));
        EXPECT_EQ(b.outcome(), BoundaryOutcome::found);
        EXPECT_LT(b.low(), threshold);
        EXPECT_GE(b.high(), threshold);
        EXPECT_EQ(b.holds_low(), false);
        EXPECT_EQ(b.holds_high(), true);
        const double width = log ? std::log(b.high() / b.low()) : b.high() - b.low();
        EXPECT_LE(width, (log ? std::log1p(s.tol) : s.tol) * (1 + 1e-9));
        EXPECT_LE(b.evaluations(), bound(s.low, s.high, s.tol, log));
        EXPECT_EQ(s.max_evaluations(), bound(s.low, s.high, s.tol, log));
      }
}

TEST(BoundarySearch, EndsThatAgreeAreNoBoundaryInRangeAfterTwoEvaluations) {
  for (const double threshold : {1e-7, 1e-3}) {  // below and above the range
    const BoundarySearch b = search_step(spec(1e-6, 1e-4, 0.01, true), threshold);
    EXPECT_EQ(b.outcome(), BoundaryOutcome::none_in_range);
    EXPECT_EQ(b.evaluations(), 2);
    EXPECT_EQ(b.low(), 1e-6);
    EXPECT_EQ(b.high(), 1e-4);
    EXPECT_EQ(b.holds_low(), b.holds_high());
  }
}

TEST(BoundarySearch, AMetricOutsideItsBracketsEndsValuesIsNotMonotone) {
  BoundarySpec s = spec(0.0, 1.0, 0.1, false);
  s.metric = "torque_out_p2p", s.test = BoundarySpec::Test::above, s.threshold = 5.0;
  // m(x) = 10 x is monotone; a bump of 20 at x in (0.4, 0.6) is not, and x = 0.5 (the
  // first midpoint) lies on it: it agrees with the high end (20 > 5) but exceeds m(1) = 10.
  auto run = [&](bool bump) {
    BoundarySearch b(s);
    while (!b.finished()) {
      const double x = b.next().at(0);
      b.record({bump && x > 0.4 && x < 0.6 ? 20.0 : 10.0 * x});
    }
    return b;
  };
  const BoundarySearch monotone = run(false), bumped = run(true);
  EXPECT_EQ(monotone.outcome(), BoundaryOutcome::found);
  EXPECT_LE(monotone.low(), 0.5);  // 10 x > 5 beyond x = 0.5
  EXPECT_GT(monotone.high(), 0.5);
  EXPECT_EQ(bumped.outcome(), BoundaryOutcome::not_monotone);
  EXPECT_NE(bumped.note().find("torque_out_p2p = 20 lies outside [0, 10]"), std::string::npos)
      << bumped.note();
  // An undefined value (NULL: no window) does not satisfy the criterion.
  EXPECT_FALSE(criterion_holds(s, std::nullopt));
}

namespace {

class BoundaryStudy : public ::testing::Test {
 public:  // also to interrupt_and_resume below
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("cyclo-boundary-") + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "cases");
    fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml",
                  dir_ / "cases/paper.yaml");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Two design points (damping 200 and 300), each searched along failure.penetration over
  // short runs whose metrics window is the whole run: a run converges exactly when
  // failure.penetration is at least its peak penetration.
  std::string study(const std::string& block = kBlock, double t_end = 0.02,
                    const std::string& grid = "{contact.damping: [200, 300]}") {
    const fs::path p = dir_ / "pen.yaml";
    std::ofstream(p) << "study: pen\ncase: cases/paper.yaml\n"
                     << fmt::format("set: {{solver.t_end: {0}, metrics.window: [0, {0}]}}\n", t_end)
                     << "sweep:\n  - grid: " << grid << "\n"
                     << block;
    return p.string();
  }
  static constexpr const char* kBlock =
      "  - boundary:\n      key: failure.penetration\n      range: [1.0e-7, 1.0e-4]\n"
      "      scale: log\n      criterion: converged\n      tol: 0.01\n";

  test::Output cyclo(const std::string& args) { return test::run_cyclo(args); }
  std::string db(const std::string& name = "results.db") { return (dir_ / name).string(); }
  std::vector<std::string> rows(const std::string& path, const std::string& select) {
    sql::Connection c(path, sql::Open::read_only);
    auto q = c.prepare(select);
    std::vector<std::string> out;
    while (q.step()) {
      std::string row;
      for (int i = 0; i < q.columns(); ++i)
        row += std::string(i ? "|" : "") + (q.is_null(i) ? std::string("NULL") : q.text(i));
      out.push_back(row);
    }
    return out;
  }
  long long count(const std::string& path, const std::string& sql) {
    return std::stoll(rows(path, sql).at(0));
  }
  // The peak penetration of one uninterrupted run at this damping (cyclo simulate).
  // Member k of an ensemble: solver.perturbation = k.
  double peak_penetration(double damping, int member = 0) {
    const std::string out = (dir_ / fmt::format("sim{}-{}", damping, member)).string();
    const test::Output o =
        cyclo(fmt::format("simulate {} --set solver.t_end=0.02 --set metrics.window=[0,0.02] --set "
                          "contact.damping={} --set solver.perturbation={} -q -o {}",
                          (dir_ / "cases/paper.yaml").string(), damping, member, out));
    EXPECT_EQ(o.code, 0) << o.out;
    const std::string json = test::read_text(out + "/metrics.json");
    double peak = 0;
    for (const char* name : {"\"penetration_ext_peak\": ", "\"penetration_int_peak\": "}) {
      const size_t at = json.find(name);
      EXPECT_NE(at, std::string::npos);
      peak = std::max(peak, std::stod(json.substr(at + std::string(name).size())));
    }
    return peak;
  }
  fs::path dir_;
};

}  // namespace

TEST_F(BoundaryStudy, BracketsThePeakPenetrationAtEveryDesignPoint) {
  const test::Output o = cyclo("run " + study() + " --db " + db() + " -j 2");
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("boundary along failure.penetration, design points: 2 found (view b_pen)"),
            std::string::npos)
      << o.out;
  const int most = bound(1e-7, 1e-4, 0.01, true);
  for (const double damping : {200.0, 300.0}) {
    const double peak = peak_penetration(damping);
    ASSERT_GT(peak, 1e-7);
    ASSERT_LT(peak, 1e-4);
    const auto b = rows(db(), fmt::format("SELECT low, high, criterion_low, criterion_high, "
                                          "evaluations, outcome FROM b_pen WHERE "
                                          "contact_damping = {}",
                                          damping));
    ASSERT_EQ(b.size(), 1u);
    double low = 0, high = 0;
    int c_low = 0, c_high = 0, evaluations = 0;
    char outcome[32] = {};
    ASSERT_EQ(std::sscanf(b[0].c_str(), "%lf|%lf|%d|%d|%d|%31s", &low, &high, &c_low, &c_high,
                          &evaluations, outcome),
              6)
        << b[0];
    SCOPED_TRACE(fmt::format("damping {}: peak {} in [{}, {}]", damping, peak, low, high));
    // converged = 1 exactly when failure.penetration >= the peak (a penetration above it
    // stops the run): the peak lies in (low, high].
    EXPECT_LT(low, peak);
    EXPECT_GE(high, peak);
    EXPECT_EQ(c_low, 0);
    EXPECT_EQ(c_high, 1);
    EXPECT_LE(std::log(high / low), std::log1p(0.01) * (1 + 1e-9));
    EXPECT_LE(evaluations, most);
    EXPECT_EQ(std::string(outcome), "found");
    // Every evaluation is an ordinary job with its row in v_pen.
    EXPECT_EQ(count(db(), fmt::format("SELECT count(*) FROM v_pen WHERE contact_damping = {} AND "
                                      "status IN ('done', 'diverged')",
                                      damping)),
              evaluations);
    EXPECT_EQ(count(db(), fmt::format("SELECT count(*) FROM v_pen WHERE contact_damping = {} AND "
                                      "converged = 1 AND failure_penetration < {:.17g}",
                                      damping, peak)),
              0);
  }
  EXPECT_EQ(count(db(), "SELECT count(*) FROM jobs"), count(db(), "SELECT count(*) FROM v_pen"));
}

TEST_F(BoundaryStudy, SameResultsAtOneAndTwoThreadsAndAReplaySimulatesNothing) {
  ASSERT_EQ(cyclo("run " + study() + " --db " + db("j1.db") + " -j 1").code, 0);
  ASSERT_EQ(cyclo("run " + study() + " --db " + db("j2.db") + " -j 2").code, 0);
  const std::string b = "SELECT * FROM b_pen ORDER BY point";
  const std::string v =
      "SELECT idx, job, status, contact_damping, failure_penetration, converged, "
      "penetration_int_peak, penetration_ext_peak FROM v_pen ORDER BY idx";
  EXPECT_EQ(rows(db("j1.db"), b), rows(db("j2.db"), b));
  EXPECT_EQ(rows(db("j1.db"), v), rows(db("j2.db"), v));
  EXPECT_EQ(rows(db("j1.db"), b).size(), 2u);
  const auto finished = rows(db("j1.db"), "SELECT hash, finished FROM jobs ORDER BY hash");
  const test::Output again = cyclo("run " + study() + " --db " + db("j1.db") + " -j 2");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("nothing to run"), std::string::npos) << again.out;
  EXPECT_EQ(rows(db("j1.db"), "SELECT hash, finished FROM jobs ORDER BY hash"), finished);
  EXPECT_EQ(rows(db("j1.db"), b), rows(db("j2.db"), b));
}

TEST_F(BoundaryStudy, MergedShardsHoldTheWholeRunsBoundaries) {
  // Each shard searches one of the two design points; merged, b_pen is the whole run's,
  // and running the study on the merged file simulates nothing.
  ASSERT_EQ(cyclo("run " + study() + " --db " + db("whole.db") + " -j 2").code, 0);
  for (int i = 0; i < 2; ++i)
    ASSERT_EQ(cyclo(fmt::format("run {} --db {} --shard {}/2", study(), db(fmt::format("s{}.db", i)), i))
                  .code,
              0);
  EXPECT_EQ(rows(db("s0.db"), "SELECT point FROM b_pen"), std::vector<std::string>{"0"});
  const test::Output m = cyclo("merge " + db("merged.db") + " " + db("s0.db") + " " + db("s1.db"));
  ASSERT_EQ(m.code, 0) << m.out;
  const std::string b = "SELECT * FROM b_pen ORDER BY point";
  EXPECT_EQ(rows(db("merged.db"), b).size(), 2u);
  EXPECT_EQ(rows(db("merged.db"), b), rows(db("whole.db"), b));
  // Merging a shard again, or into a file that holds a point's search already, keeps it.
  ASSERT_EQ(cyclo("merge " + db("merged.db") + " " + db("s1.db")).code, 0);
  EXPECT_EQ(rows(db("merged.db"), b), rows(db("whole.db"), b));
  const test::Output again = cyclo("run " + study() + " --db " + db("merged.db") + " -j 2");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("nothing to run"), std::string::npos) << again.out;
  EXPECT_EQ(rows(db("merged.db"), b), rows(db("whole.db"), b));
}

// Ctrl-C once `stored` evaluation jobs are stored, then the same run again: it runs only
// what was not stored, leaves what was stored as it was, and ends with the search of a run
// that was never interrupted. Longer runs (0.05 s) so that Ctrl-C lands mid-search.
void interrupt_and_resume(BoundaryStudy& t, const std::string& block, const std::string& grid,
                          long long stored, long long points, long long members) {
  const std::string s = t.study(block, 0.05, grid);
  const std::string database = t.db();
  const pid_t child = fork();
  if (child == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, STDOUT_FILENO);
    dup2(devnull, STDERR_FILENO);
    execl(CYCLO_EXE, "cyclo", "run", s.c_str(), "--db", database.c_str(), "-j", "2",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    try {
      if (fs::exists(database) &&
          t.count(database, "SELECT count(*) FROM jobs WHERE status IN ('done', 'diverged')") >=
              stored)
        break;
    } catch (const std::exception&) {
    }
  }
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 130);
  const long long kept =
      t.count(database, "SELECT count(*) FROM jobs WHERE status IN ('done', 'diverged')");
  const auto kept_rows = t.rows(database,
                                "SELECT hash, finished FROM jobs WHERE status IN "
                                "('done', 'diverged') ORDER BY hash");
  EXPECT_EQ(t.count(database, "SELECT count(*) FROM b_pen WHERE outcome = 'searching'"), points);

  const test::Output resumed = t.cyclo("run " + s + " --db " + database + " -j 2");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  const long long total = t.count(database, "SELECT count(*) FROM v_pen");
  EXPECT_EQ(total, members * t.count(database, "SELECT sum(evaluations) FROM b_pen"));
  // It ran exactly the evaluations' jobs not stored before, and left those stored as they were.
  EXPECT_NE(resumed.out.find(fmt::format("{} already stored; ran {}:", kept, total - kept)),
            std::string::npos)
      << resumed.out;
  for (const auto& r : kept_rows)
    EXPECT_EQ(t.count(database, fmt::format("SELECT count(*) FROM jobs WHERE hash || '|' || "
                                            "finished = '{}'",
                                            r)),
              1)
        << r;
  EXPECT_EQ(t.count(database, "SELECT count(*) FROM b_pen WHERE outcome = 'found'"), points);
  ASSERT_EQ(t.cyclo("run " + s + " --db " + t.db("whole.db") + " -j 1").code, 0);
  EXPECT_EQ(t.rows(database, "SELECT * FROM b_pen ORDER BY point"),
            t.rows(t.db("whole.db"), "SELECT * FROM b_pen ORDER BY point"));
}

TEST_F(BoundaryStudy, AnInterruptedStudyResumesSimulatingNothingStored) {
  interrupt_and_resume(*this, kBlock, "{contact.damping: [200, 300]}", 5, 2, 1);
}

// With members the interruption lands between an evaluation's members: 3 an evaluation,
// the first round (the range's two ends) is 6 jobs, Ctrl-C after the 7th, while the two
// threads run the second round's members (unless the signal comes after its 9th: the
// assertions hold either way). The resumed run completes that evaluation with the members
// it lacks.
TEST_F(BoundaryStudy, AnInterruptedStudyWithMembersResumesSimulatingNothingStored) {
  interrupt_and_resume(*this, std::string(kBlock) + "      members: 3\n",
                       "{contact.damping: [200]}", 7, 1, 3);
}

TEST_F(BoundaryStudy, NoBoundaryInRangeIsAnOutcomeNotAnError) {
  const std::string block =
      "  - boundary: {key: failure.penetration, range: [1.0e-3, 1.0e-2], scale: log, "
      "criterion: converged, tol: 0.01}\n";
  const test::Output o = cyclo("run " + study(block) + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(rows(db(),
                 "SELECT contact_damping, low, high, criterion_low, criterion_high, "
                 "evaluations, outcome FROM b_pen ORDER BY point"),
            (std::vector<std::string>{"200|0.001|0.01|1|1|2|none_in_range",
                                      "300|0.001|0.01|1|1|2|none_in_range"}));
}

TEST_F(BoundaryStudy, BadBlocksAreRefusedWithTheirPlace) {
  struct Bad {
    std::string block, message;
  };
  const std::string head = "  - boundary:\n      key: ";
  const std::vector<Bad> bad = {
      {head +
           "profile.curvature\n      range: [1, 2]\n      criterion: converged\n      tol: 0.1\n",
       "pen.yaml:7:12: boundary.key: profile.curvature is not a real number"},
      {head +
           "profile.points\n      range: [1000, 2000]\n      criterion: converged\n      tol: 10\n",
       "pen.yaml:7:12: boundary.key: profile.points is not a real number"},
      {head +
           "solver.dt\n      range: [1.0e-5, 1.0e-5]\n      criterion: converged\n      tol: 0.1\n",
       "pen.yaml:8:14: boundary.range: its ends are equal"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: 0\n",
       "pen.yaml:10:12: boundary.tol: expected a number > 0"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: -1\n",
       "pen.yaml:10:12: boundary.tol: expected a number > 0"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: convergd\n      tol: 0.1\n",
       "pen.yaml:9:18: boundary.criterion: unknown metric convergd — did you mean converged?"},
      {head + "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: {metric: torque_out_p2q, "
              "above: 1}\n      tol: 0.1\n",
       "pen.yaml:9:27: boundary.criterion: unknown metric torque_out_p2q"},
      {head + "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: torque_out_p2p\n      "
              "tol: 0.1\n",
       "pen.yaml:9:18: boundary.criterion: torque_out_p2p is not a 0/1 metric"},
      {head + "solver.dt\n      range: [0, 1.0e-5]\n      scale: log\n      criterion: converged\n"
              "      tol: 0.1\n",
       "pen.yaml:8:14: boundary.range: scale log needs positive ends"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: 0.1\n"
           "      members: 2\n",
       "pen.yaml:11:16: boundary.members: expected an odd whole number from 1 to 1001"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: 0.1\n"
           "      members: 0\n",
       "pen.yaml:11:16: boundary.members: expected an odd whole number from 1 to 1001"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: 0.1\n"
           "      members: 3\nensemble: {members: 3}\n",
       "pen.yaml:6:5: boundary.members: the study also has an ensemble: key"},
      {head +
           "contact.damping\n      range: [100, 300]\n      criterion: converged\n      tol: 1\n",
       "pen.yaml:5:5: contact.damping is searched by the boundary block at"},
      {head +
           "solver.dt\n      range: [1.0e-6, 1.0e-5]\n      criterion: converged\n      tol: 0.1\n"
           "      tolerance: 0.1\n",
       "pen.yaml:11:7: boundary: unknown key tolerance"},
  };
  for (const Bad& b : bad) {
    const test::Output o = cyclo("run " + study(b.block) + " --db " + db());
    EXPECT_EQ(o.code, 2) << b.block << o.out;
    EXPECT_NE(o.out.find(b.message), std::string::npos) << b.block << o.out;
  }
  EXPECT_FALSE(fs::exists(db()));
}

TEST_F(BoundaryStudy, ExpandListsTheDesignPointsAndTheBound) {
  const test::Output o = cyclo("expand " + study());
  ASSERT_EQ(o.code, 0) << o.out;
  // ln(1000) / ln(1.01) = 694.2: 10 bisections, 12 evaluations.
  EXPECT_NE(o.out.find("2 design points, each searched along failure.penetration in [1e-07, "
                       "0.0001] (log scale, tol 0.01): at most 12 evaluations each, at most 24 "
                       "jobs in all"),
            std::string::npos)
      << o.out;
  EXPECT_EQ(bound(1e-7, 1e-4, 0.01, true), 12);
}

TEST(BoundarySearch, AnEvaluationOfMembersHoldsWhenMostOfThemHold) {
  BoundarySpec s = spec(1e-6, 1e-4, 0.01, true);
  s.members = 3;
  EXPECT_TRUE(majority_holds(s, {1.0, 0.0, 1.0}));
  EXPECT_FALSE(majority_holds(s, {1.0, 0.0, 0.0}));
  EXPECT_FALSE(majority_holds(s, {1.0, std::nullopt, 0.0}));  // undefined: does not hold
  EXPECT_TRUE(majority_holds(s, {std::nullopt, 1.0, 1.0}));
  // Three members whose thresholds differ: the search brackets their median.
  const double thresholds[] = {3.3e-6, 3.1e-6, 3.2e-6};
  BoundarySearch b(s);
  while (!b.finished()) {
    const double x = b.next().at(0);
    b.record({x >= thresholds[0] ? 1.0 : 0.0, x >= thresholds[1] ? 1.0 : 0.0,
              x >= thresholds[2] ? 1.0 : 0.0});
  }
  EXPECT_EQ(b.outcome(), BoundaryOutcome::found);
  EXPECT_LT(b.low(), 3.2e-6);
  EXPECT_GE(b.high(), 3.2e-6);
  EXPECT_LE(std::log(b.high() / b.low()), std::log1p(0.01) * (1 + 1e-9));
}

// members: 3 — each evaluation is solver.perturbation 0, 1, 2 at job indices
// (d * E + e) * 3 + k, and the criterion holds where it holds for two of the three: the
// bracket holds the median of the members' own peak penetrations.
TEST_F(BoundaryStudy, MembersBracketTheMedianOfTheirPeaksAtAnyThreadCount) {
  const std::string block = std::string(kBlock) + "      members: 3\n";
  const std::string s = study(block, 0.02, "{contact.damping: [200]}");
  const test::Output o = cyclo("run " + s + " --db " + db("j2.db") + " -j 2");
  ASSERT_EQ(o.code, 0) << o.out;
  const int most = bound(1e-7, 1e-4, 0.01, true);  // evaluations (points), 12
  std::vector<double> peaks;
  for (int k = 0; k < 3; ++k) peaks.push_back(peak_penetration(200, k));
  std::vector<double> sorted = peaks;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[1];
  const auto b = rows(db("j2.db"),
                      "SELECT low, high, criterion_low, criterion_high, evaluations, "
                      "outcome FROM b_pen");
  ASSERT_EQ(b.size(), 1u);
  double low = 0, high = 0;
  int c_low = 0, c_high = 0, evaluations = 0;
  char outcome[32] = {};
  ASSERT_EQ(std::sscanf(b[0].c_str(), "%lf|%lf|%d|%d|%d|%31s", &low, &high, &c_low, &c_high,
                        &evaluations, outcome),
            6)
      << b[0];
  SCOPED_TRACE(fmt::format("peaks {:.17g} {:.17g} {:.17g} in [{}, {}]", peaks[0], peaks[1],
                           peaks[2], low, high));
  EXPECT_LT(low, median);
  EXPECT_GE(high, median);
  EXPECT_EQ(c_low, 0);
  EXPECT_EQ(c_high, 1);
  EXPECT_LE(std::log(high / low), std::log1p(0.01) * (1 + 1e-9));
  EXPECT_EQ(std::string(outcome), "found");
  EXPECT_LE(evaluations, most);
  // b_pen counts points; v_pen holds their 3 members each, member k at index e * 3 + k.
  EXPECT_EQ(rows(db("j2.db"), "PRAGMA table_info(b_pen)").size(), 9u);  // as with members: 1
  EXPECT_EQ(count(db("j2.db"), "SELECT count(*) FROM v_pen WHERE status IN ('done', 'diverged')"),
            3 * evaluations);
  EXPECT_LE(count(db("j2.db"), "SELECT count(*) FROM jobs"), 3 * most);
  EXPECT_EQ(count(db("j2.db"), "SELECT count(*) FROM v_pen WHERE solver_perturbation != idx % 3"),
            0);
  EXPECT_EQ(count(db("j2.db"), "SELECT count(DISTINCT failure_penetration) FROM v_pen"),
            evaluations);
  EXPECT_EQ(count(db("j2.db"), "SELECT max(idx) FROM v_pen"), 3 * evaluations - 1);
  ASSERT_EQ(cyclo("run " + s + " --db " + db("j1.db") + " -j 1").code, 0);
  const std::string all_b = "SELECT * FROM b_pen ORDER BY point";
  const std::string all_v =
      "SELECT idx, job, status, solver_perturbation, failure_penetration, converged, "
      "penetration_int_peak, penetration_ext_peak FROM v_pen ORDER BY idx";
  EXPECT_EQ(rows(db("j1.db"), all_b), rows(db("j2.db"), all_b));
  EXPECT_EQ(rows(db("j1.db"), all_v), rows(db("j2.db"), all_v));
  // Run again: everything is stored, nothing is simulated.
  const auto finished = rows(db("j1.db"), "SELECT hash, finished FROM jobs ORDER BY hash");
  const test::Output again = cyclo("run " + s + " --db " + db("j1.db") + " -j 2");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("nothing to run"), std::string::npos) << again.out;
  EXPECT_EQ(rows(db("j1.db"), "SELECT hash, finished FROM jobs ORDER BY hash"), finished);

  // Member 0 of an evaluation is the job members: 1 runs there (the same id).
  ASSERT_EQ(cyclo("run " + study(kBlock, 0.02, "{contact.damping: [200]}") + " --db " +
                  db("one.db") + " -j 2")
                .code,
            0);
  EXPECT_EQ(rows(db("j2.db"), "SELECT job FROM v_pen WHERE idx IN (0, 3) ORDER BY idx"),
            rows(db("one.db"), "SELECT job FROM v_pen WHERE idx IN (0, 1) ORDER BY idx"));
}

TEST_F(BoundaryStudy, MembersWithAnotherSourceOfPerturbationsAreRefused) {
  const std::string block = std::string(kBlock) + "      members: 3\n";
  const test::Output swept =
      cyclo("run " + study(block, 0.02, "{contact.damping: [200], solver.perturbation: [0, 1]}") +
            " --db " + db());
  EXPECT_EQ(swept.code, 2) << swept.out;
  EXPECT_NE(swept.out.find("pen.yaml:6:5: boundary.members: the sweep also sweeps "
                           "solver.perturbation"),
            std::string::npos)
      << swept.out;
  const test::Output set =
      cyclo("run " + study(block) + " --db " + db() + " --set solver.perturbation=1");
  EXPECT_EQ(set.code, 2) << set.out;
  EXPECT_NE(set.out.find("pen.yaml:6:5: boundary.members: solver.perturbation is also set to 1"),
            std::string::npos)
      << set.out;
  EXPECT_FALSE(fs::exists(db()));
}
