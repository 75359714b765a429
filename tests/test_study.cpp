// Study files: expansion, generators, repeats, identity and refusals with their place.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <set>

#include "runner/case_file.h"
#include "runner/errors.h"
#include "runner/study.h"
#include "tests/command.h"

using namespace cyclo;
namespace fs = std::filesystem;

namespace {

// A study file written next to a copy of the paper case, in a fresh temporary directory.
class StudyFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cyclo-study-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_ / "cases");
    fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml", dir_ / "cases/paper.yaml",
                  fs::copy_options::overwrite_existing);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& sweep, const std::string& extra = "") {
    const fs::path p = dir_ / "study.yaml";
    std::ofstream(p) << "study: test\ncase: cases/paper.yaml\n" << extra << "sweep:\n" << sweep;
    return p.string();
  }
  std::vector<Job> jobs(const Study& s) {
    std::vector<Job> out;
    JobSequence seq(s);
    Job j;
    while (seq.next(j)) out.push_back(j);
    return out;
  }
  // The InputError of a study file with exactly this text ("" if none).
  std::string error_of_text(const std::string& text, long long max_jobs = 1'000'000) {
    const fs::path p = dir_ / "s.yaml";
    std::ofstream(p) << text;
    try {
      Study s = load_study(p.string(), {}, max_jobs);
      jobs(s);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  std::string error(const std::string& sweep, const std::string& extra = "",
                    std::vector<std::string> sets = {}) {
    try {
      Study s = load_study(write(sweep, extra), sets);
      jobs(s);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

}  // namespace

TEST_F(StudyFile, GridIsTheProductWithTheLastKeyFastest) {
  const Study s = load_study(write("  - grid:\n      profile.fd_step: [1.0e-3, 1.0e-2]\n"
                                   "      contact.damping: {linspace: [200, 300, 3]}\n"));
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 6u);
  EXPECT_EQ(s.swept_names(), (std::vector<std::string>{"profile.fd_step", "contact.damping"}));
  EXPECT_EQ(j[0].value.profile.fd_step, 1e-3);
  EXPECT_EQ(j[0].value.contact.damping, 200);
  EXPECT_EQ(j[1].value.contact.damping, 250);
  EXPECT_EQ(j[2].value.contact.damping, 300);
  EXPECT_EQ(j[3].value.profile.fd_step, 1e-2);
  for (size_t i = 0; i < j.size(); ++i) EXPECT_EQ(j[i].index, static_cast<long long>(i));
}

TEST_F(StudyFile, GeneratorsGiveTheirValues) {
  const Study s = load_study(write("  - zip:\n      profile.fd_step: {logspace: [1.0e-4, 1.0, 5]}\n"
                                   "      profile.points: {range: [1000, 6000, 1000]}\n"));
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 5u);
  const double expect[] = {1e-4, 1e-3, 1e-2, 1e-1, 1.0};
  for (int i = 0; i < 5; ++i) {
    // The decimals typed, exactly: exp/log alone give 0.010000000000000005 for 1e-2, which
    // `WHERE profile_fd_step = 0.01` would not find.
    EXPECT_EQ(j[i].value.profile.fd_step, expect[i]) << i;
    EXPECT_EQ(j[i].value.profile.points, 1000 * (i + 1));
  }
}

// A generated value within 1e-12 relative of a decimal of at most 8 significant digits is
// that decimal; any other value is left as computed.
TEST(TypedDecimal, GeneratedValuesAreTheDecimalsAUserTypes) {
  EXPECT_EQ(typed_decimal(0.010000000000000005), 0.01);  // logspace [1e-4, 1, 5], before
  EXPECT_EQ(typed_decimal(0.0010000000000000002), 0.001);
  EXPECT_EQ(typed_decimal(0.10000000000000006), 0.1);
  EXPECT_EQ(typed_decimal(0.1 + 2 * 0.1), 0.3);  // 0.30000000000000004
  EXPECT_EQ(typed_decimal(-(0.1 + 2 * 0.1)), -0.3);
  EXPECT_EQ(typed_decimal(300.00000000000006), 300);
  EXPECT_EQ(typed_decimal(12345678 * (1 + 4e-13)), 12345678);  // 8 digits
  EXPECT_EQ(typed_decimal(1.2345678e-7 * (1 + 4e-13)), 1.2345678e-7);
  // No decimal that short is that close: the value stays, bit for bit.
  for (double x : {1.0 / 3, 4.0 / 3, 1.0 / 6, 2.0 / 7, 123456789.0, 1.23456789,
                   0.3 * (1 + 1e-11), 0.3 * (1 - 1e-11), 5e-324, 1.7976931348623157e308})
    EXPECT_EQ(typed_decimal(x), x) << x;
  EXPECT_EQ(typed_decimal(0.0), 0.0);
  EXPECT_TRUE(std::isinf(typed_decimal(INFINITY)));
}

TEST_F(StudyFile, LinspaceRangeAndCenteredGiveTypedDecimals) {
  auto values = [&](const std::string& block) {
    std::vector<double> d;
    for (const auto& j : jobs(load_study(write(block)))) d.push_back(j.value.contact.damping);
    return d;
  };
  using V = std::vector<double>;
  // Computed, these are 0.30000000000000004; 0.09999999999999999, 0.19999999999999998,
  // 0.39999999999999997; 0.19999999999999998, 0.09999999999999998.
  EXPECT_EQ(values("  - grid: {contact.damping: {range: [0.1, 0.5, 0.1]}}\n"), (V{0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(values("  - grid: {contact.damping: {linspace: [0, 0.7, 8]}}\n"),
            (V{0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}));
  EXPECT_EQ(values("  - centered: {center: {contact.damping: 0.3}, steps: {contact.damping: [0.1, 2]}}\n"),
            (V{0.3, 0.4, 0.5, 0.2, 0.1}));
  // range's stop is excluded as the decimal: 0.7 + 2 * 0.1 = 0.8999999999999999 is 0.9.
  EXPECT_EQ(values("  - grid: {contact.damping: {range: [0.7, 0.9, 0.1]}}\n"), (V{0.7, 0.8}));
  // Thirds are no short decimal: they stay as computed.
  EXPECT_EQ(values("  - grid: {contact.damping: {linspace: [0, 1, 4]}}\n"), (V{0, 1.0 / 3, 2.0 / 3, 1}));
}

TEST_F(StudyFile, ListCenteredAndRandomBlocks) {
  const Study s = load_study(write(
      "  - list: [{profile.curvature: analytic}, {profile.curvature: circle3, profile.points: 600}]\n"
      "  - centered: {center: {contact.damping: 300}, steps: {contact.damping: [50, 2]}}\n"
      "  - random: {samples: 20, seed: 7, vary: {contact.damping: {uniform: [100, 500]},\n"
      "             profile.fd_step: {loguniform: [1.0e-4, 1.0]}}}\n"));
  const auto j = jobs(s);
  // 2 + (1 + 2*2) + 20, and the centre (damping 300, every other key default) repeats
  // nothing but is one case: the base case has damping 300 too, which no block repeats.
  ASSERT_EQ(j.size(), 27u);
  EXPECT_EQ(j[1].value.profile.points, 600);
  EXPECT_EQ(j[1].value.profile.curvature, CurvatureMethod::circle3);
  std::vector<double> centered;
  for (int i = 2; i < 7; ++i) centered.push_back(j[i].value.contact.damping);
  EXPECT_EQ(centered, (std::vector<double>{300, 350, 400, 250, 200}));
  // Latin hypercube: each of the 20 equal strata of each variable holds exactly one sample.
  std::set<int> damping_strata, h_strata;
  for (int i = 7; i < 27; ++i) {
    const double d = j[i].value.contact.damping, h = j[i].value.profile.fd_step;
    ASSERT_GE(d, 100);
    ASSERT_LT(d, 500);
    damping_strata.insert(static_cast<int>((d - 100) / 400 * 20));
    h_strata.insert(static_cast<int>((std::log10(h) + 4) / 4 * 20 + 1e-9));
  }
  EXPECT_EQ(damping_strata.size(), 20u);
  EXPECT_EQ(h_strata.size(), 20u);
  // The same seed gives the same samples.
  const auto again = jobs(load_study(s.path));
  for (int i = 7; i < 27; ++i) EXPECT_EQ(again[i].value.contact.damping, j[i].value.contact.damping);
}

TEST_F(StudyFile, RepeatsAreOneJob) {
  // damping 300 and 300.0 are the same case; so is 300 in two blocks.
  const Study s = load_study(write("  - grid: {contact.damping: [300, 300.0, 200]}\n"
                                   "  - list: [{contact.damping: 200}, {contact.damping: 100}]\n"));
  JobSequence seq(s);
  Job j;
  std::vector<double> d;
  while (seq.next(j)) d.push_back(j.value.contact.damping);
  EXPECT_EQ(d, (std::vector<double>{300, 200, 100}));
  EXPECT_EQ(seq.repeats(), 2);
  EXPECT_EQ(s.raw_size(), 5);
}

TEST_F(StudyFile, BatchesGiveTheJobsOneAtATimeGives) {
  // 3000 grid points, every damping value of the second block a repeat of the first's, an
  // ensemble of 2 (points counted per member pair): batches of 1, 7 and 4096 (two threads)
  // give the same jobs, indices, points and repeats, with repeats across batch boundaries.
  const Study s = load_study(write("  - grid: {contact.damping: {linspace: [100, 1000, 1000]}, "
                                   "profile.points: [1000, 2000, 4000]}\n"
                                   "  - grid: {contact.damping: {linspace: [100, 1000, 1000]}, "
                                   "profile.points: [2000, 8000]}\n"
                                   "ensemble: {members: 2}\n"));
  auto walk = [&](size_t n) {
    JobSequence seq(s);
    std::vector<Job> all;
    while (seq.next(n, all)) {}
    return std::pair{all, seq.repeats()};
  };
  const auto [one, one_repeats] = walk(1);
  ASSERT_EQ(one.size(), 8000u);  // 4 distinct N x 1000 dampings x 2 members
  EXPECT_EQ(one_repeats, 2000);  // N = 2000 again, 1000 dampings x 2 members
  for (size_t n : {7u, 4096u}) {
    const auto [batch, repeats] = walk(n);
    EXPECT_EQ(repeats, one_repeats) << n;
    ASSERT_EQ(batch.size(), one.size()) << n;
    for (size_t i = 0; i < one.size(); ++i) {
      ASSERT_EQ(batch[i].index, static_cast<long long>(i)) << n;
      ASSERT_EQ(batch[i].point, one[i].point) << n << " " << i;
      ASSERT_EQ(case_fingerprint(batch[i].value), case_fingerprint(one[i].value)) << n << " " << i;
      ASSERT_EQ(batch[i].block, one[i].block);
      ASSERT_EQ(batch[i].local, one[i].local);
    }
  }
  EXPECT_EQ(one.back().point, 3999);
  // One at a time (next(Job&) makes them a batch ahead): the same jobs, unique() counting
  // those given; then a batch after 1500 of them goes on where they stopped.
  auto same = [&](const Job& j, size_t i) {
    return j.index == one[i].index && j.point == one[i].point &&
           case_fingerprint(j.value) == case_fingerprint(one[i].value);
  };
  JobSequence seq(s);
  Job j;
  size_t given = 0;
  while (seq.next(j)) {
    ASSERT_TRUE(same(j, given)) << given;
    ASSERT_EQ(seq.unique(), static_cast<long long>(++given));
  }
  EXPECT_EQ(given, one.size());
  EXPECT_EQ(seq.repeats(), one_repeats);
  JobSequence mixed(s);
  for (size_t i = 0; i < 1500; ++i) ASSERT_TRUE(mixed.next(j) && same(j, i)) << i;
  std::vector<Job> rest;
  mixed.next(one.size(), rest);
  ASSERT_EQ(rest.size(), one.size() - 1500);
  for (size_t i = 0; i < rest.size(); ++i) ASSERT_TRUE(same(rest[i], 1500 + i)) << i;
}

// The repeat check's set, grown from empty far beyond its first table (a study's set is
// sized once for it; one of more than 2^21 jobs grows): every fingerprint is found again
// after each growth, the empty-slot mark {0, 0} is a fingerprint like the others, and
// fingerprints that share their first word (their slot) are told apart.
TEST(FingerprintSet, GrowsAndFindsEveryRepeat) {
  FingerprintSet set;
  auto f = [](uint64_t i) { return std::pair<uint64_t, uint64_t>{i * 0x9e3779b97f4a7c15u, i}; };
  for (uint64_t i = 0; i < 100'000; ++i) ASSERT_TRUE(set.insert(f(i))) << i;  // f(0) = {0, 0}
  EXPECT_EQ(set.size(), 100'000u);
  for (uint64_t i = 0; i < 100'000; ++i) ASSERT_FALSE(set.insert(f(i))) << i;
  EXPECT_TRUE(set.insert({0, 1}));  // the slot of {0, 0}, another fingerprint
  EXPECT_TRUE(set.insert({f(7).first, 8}));
  EXPECT_FALSE(set.insert({0, 1}));
  EXPECT_EQ(set.size(), 100'002u);
  FingerprintSet reserved;
  reserved.reserve(10);
  for (uint64_t i = 1; i <= 5000; ++i) ASSERT_TRUE(reserved.insert({i, i}));
  EXPECT_FALSE(reserved.insert({4999, 4999}));
}

TEST_F(StudyFile, SetsApplyToEveryJobAndCannotTouchSweptKeys) {
  const std::string sets[] = {"solver.t_end=0.1", "metrics.window=[0.05, 0.1]"};
  const Study s = load_study(write("  - grid: {contact.damping: [100, 200]}\n", "set: {profile.points: 600}\n"), sets);
  for (const auto& j : jobs(s)) {
    EXPECT_EQ(j.value.solver.t_end, 0.1);
    EXPECT_EQ(j.value.profile.points, 600);
  }
  EXPECT_NE(error("  - grid: {contact.damping: [100, 200]}\n", "", {"contact.damping=5"})
                .find("contact.damping is swept by the study; it cannot also be set"),
            std::string::npos);
}

TEST_F(StudyFile, DefinitionHashFollowsEveryPart) {
  const Study a = load_study(write("  - grid: {contact.damping: [100, 200]}\n"));
  const std::string sets[] = {"metrics.window=[0.05, 0.1]", "solver.t_end=0.1"};
  const Study b = load_study(a.path, sets);
  EXPECT_NE(a.definition_sha256(), b.definition_sha256());
  EXPECT_EQ(a.definition_sha256(), load_study(a.path).definition_sha256());
}

TEST_F(StudyFile, BadInputIsRefusedWithItsPlace) {
  struct Bad {
    std::string sweep, extra, expect;
  } cases[] = {
      {"  - grid: {profile.point: [1, 2]}\n", "",
       "study.yaml:4:12: unknown key profile.point in the sweep — did you mean profile.points?"},
      {"  - grid: {profile.points: [1000, -5]}\n", "",
       "study.yaml:4:35: profile.points: must be at least 3 (got -5)"},
      {"  - grid: {profile.points: {linspace: [-10, 10, 3]}}\n", "",
       "profile.points: must be at least 3 (got -10)"},
      {"  - zip: {profile.points: [1000, 2000], contact.damping: [1, 2, 3]}\n", "",
       "zip: the lists have unequal lengths (2 and 3)"},
      {"  - grid: {contact.damping: []}\n", "", "the sweep gives no values"},
      {"  - grid: {profile.points: {linspace: [1000, 2000, 3.5]}}\n", "", "whole number n"},
      {"  - grid: {profile.points: {linspace: [1000, 2001, 3]}}\n", "", "expected an integer"},
      {"  - grid: {profile.curvature: {linspace: [1, 2, 2]}}\n", "", "needs a numeric key"},
      {"  - cube: {contact.damping: [1]}\n", "", "unknown sweep block cube"},
      {"  - grid: {output.every: [1, 2]}\n", "", "output.every is an output setting"},
      {"  - grid: {contact.damping: [1]}\n", "cases: x\n", "unknown study key cases"},
      {"  - grid: {solver.dt: [1.0, 1.0e-5]}\n", "",
       "study.yaml:4:24: solver.t_end: must be at least 1 (got 0.5) (in job 0: solver.dt = 1)"},
  };
  for (const auto& bad : cases) {
    const std::string e = error(bad.sweep, bad.extra);
    if (bad.expect.empty()) {
      EXPECT_NE(e, "") << bad.sweep;
      continue;
    }
    EXPECT_NE(e.find(bad.expect), std::string::npos) << bad.sweep << " gave: " << e;
  }
}

TEST_F(StudyFile, StudyNamesAreLettersDigitsDashAndUnderscore) {
  const fs::path p = dir_ / "s.yaml";
  std::ofstream(p) << "study: x\"; DROP TABLE jobs; --\ncase: cases/paper.yaml\n"
                      "sweep:\n  - grid: {contact.damping: [1]}\n";
  try {
    load_study(p.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.yaml:1:8: study: the name"), std::string::npos)
        << e.what();
  }
}

TEST_F(StudyFile, MissingCaseFileAndTooManyJobsAreRefused) {
  const fs::path p = dir_ / "s.yaml";
  std::ofstream(p) << "study: s\ncase: nowhere.yaml\nsweep:\n  - grid: {contact.damping: [1]}\n";
  try {
    load_study(p.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.yaml:2:7: case: cannot read the case file"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(load_study(write("  - grid: {contact.damping: {linspace: [1, 2, 1001]},\n"
                                "            profile.points: {range: [1000, 2000, 1]}}\n")),
               InputError);
}

TEST_F(StudyFile, LargeStudiesExpandLazily) {
  // A million-job study is counted without expanding it, and walked job by job: only one
  // case is held at a time (bench_runner times the full walk of 10^6 jobs).
  const Study big = load_study(write("  - grid: {contact.damping: {linspace: [100, 500, 1000]},\n"
                                     "            profile.fd_step: {logspace: [1.0e-4, 1.0, 1000]}}\n"));
  EXPECT_EQ(big.raw_size(), 1'000'000);
  const Study s = load_study(write("  - grid: {contact.damping: {linspace: [100, 500, 200]},\n"
                                   "            profile.fd_step: {logspace: [1.0e-4, 1.0, 500]}}\n"));
  JobSequence seq(s);
  Job j;
  long long n = 0;
  double last_h = 0;
  while (seq.next(j)) {
    EXPECT_EQ(j.index, n++);
    last_h = j.value.profile.fd_step;
  }
  EXPECT_EQ(n, 100'000);
  EXPECT_EQ(last_h, 1.0);
}

TEST_F(StudyFile, ValuesAndKeysOfTheWrongKindAreRefusedWithTheirPlace) {
  // Each once an uncaught yaml-cpp conversion (exit 134).
  const std::string sweep = "sweep:\n  - grid: {contact.damping: [1]}\n";
  struct Bad {
    std::string text, expect;
  } cases[] = {
      {"study: {a: 1}\ncase: cases/paper.yaml\n" + sweep, "s.yaml:1:8: study: expected a string, got a map"},
      {"study: x\ncase: [x]\n" + sweep, "s.yaml:2:7: case: expected a string, got a list"},
      {"study: x\ncase: cases/paper.yaml\ndb: {a: 1}\n" + sweep, "s.yaml:3:5: db: expected a string, got a map"},
      {"study: x\ncase: cases/paper.yaml\ndescription: [1]\n" + sweep,
       "s.yaml:3:14: description: expected a string, got a list"},
      {"study: x\ncase: cases/paper.yaml\n? [a]\n: 1\n" + sweep, "s.yaml:3:3: expected a study key"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - grid: {[profile.points]: [500]}\n",
       "s.yaml:4:12: expected a case key, got a list"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - {[grid]: {contact.damping: [1]}}\n",
       "s.yaml:4:5: a sweep block is a map with one of grid, zip, list, centered, random"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - list: [{[a]: 1}]\n",
       "s.yaml:4:13: expected a case key, got a list"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - random: {samples: 2, vary: {contact.damping: {[u]: [1, 2]}}}\n",
       "s.yaml:4:50: contact.damping: expected {uniform: [a, b]}"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - random: {samples: 2, vary: {contact.damping: {uniform: 3}}}\n",
       "s.yaml:4:50: contact.damping: expected {uniform: [a, b]}"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - centered: {center: {contact.damping: 300}, steps: {contact.damping: 5}}\n",
       "contact.damping: steps are [step, count]"},
      {"study: x\ncase: cases/paper.yaml\nsweep:\n  - grid: {profile: [1]}\n",
       "s.yaml:4:12: profile is a section; sweep its keys by their dotted names (profile.KEY)"},
  };
  for (const auto& bad : cases) {
    const std::string e = error_of_text(bad.text);
    EXPECT_NE(e.find(bad.expect), std::string::npos) << bad.text << " gave: " << e;
  }
}

TEST_F(StudyFile, CommandsRefuseValuesOfTheWrongKind) {
  const fs::path p = dir_ / "s.yaml";
  std::ofstream(p) << "study: {a: 1}\ncase: cases/paper.yaml\nsweep:\n  - grid: {contact.damping: [1]}\n";
  const auto o = test::run_cyclo("expand " + test::shell_quote(p.string()));
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("s.yaml:1:8: study: expected a string, got a map"), std::string::npos) << o.out;
}

TEST_F(StudyFile, EmptyNameOrDatabaseIsRefused) {
  // Once named "null", its results in a file named null.
  const std::string rest = "case: cases/paper.yaml\nsweep:\n  - grid: {contact.damping: [1]}\n";
  EXPECT_NE(error_of_text("study:\n" + rest).find("s.yaml:1:1: study: expected a string, got nothing"),
            std::string::npos);
  EXPECT_NE(error_of_text("study: ''\n" + rest).find("s.yaml:1:8: study: the name '' may use only"),
            std::string::npos);
  EXPECT_NE(error_of_text("study: x\ndb:\n" + rest).find("s.yaml:2:1: db: expected a string, got nothing"),
            std::string::npos);
  EXPECT_NE(error_of_text("study: x\ndb: ''\n" + rest)
                .find("s.yaml:2:5: db: expected a file name, got an empty string"),
            std::string::npos);
  EXPECT_EQ(error_of_text("study: x\ndescription:\n" + rest), "");
}

TEST_F(StudyFile, ANullCentreIsRefused) {
  const std::string e = error("  - centered: {center: {stiffness.k_min: null}, steps: {stiffness.k_min: [1, 2]}}\n");
  EXPECT_NE(e.find("study.yaml:4:42: stiffness.k_min: the centre of a stepped key must be a "
                   "number, not null"),
            std::string::npos)
      << e;
}

TEST_F(StudyFile, CountsOutOfRangeAreRefusedBeforeTheValuesAreMade) {
  // Two 2^63 - 1 (or 2^62) sample counts once wrapped negative and passed --max-jobs.
  for (const char* n : {"9223372036854775807", "4611686018427387904"}) {
    const std::string block = fmt::format(
        "  - random: {{samples: {}, vary: {{contact.damping: {{uniform: [100, 500]}}}}}}\n", n);
    const std::string e = error(block + block);
    EXPECT_NE(e.find("study.yaml:4:3: the study has over 9223372036854775807 jobs, more than "
                     "--max-jobs 1000000"),
              std::string::npos)
        << e;
  }
  std::string e = error("  - grid: {contact.damping: {linspace: [100, 300, 10000000]}}\n");
  EXPECT_NE(e.find("study.yaml:4:40: contact.damping: linspace gives 10000000 values, more than "
                   "--max-jobs 1000000"),
            std::string::npos)
      << e;
  e = error("  - grid: {contact.damping: {range: [100, 300, 1.0e-4]}}\n");
  EXPECT_NE(e.find("contact.damping: range gives 2000000 values, more than --max-jobs 1000000"),
            std::string::npos)
      << e;
  // A step count that no int holds once expanded only the centre.
  for (const char* count : {"1e12", "3e9"}) {
    e = error(fmt::format("  - centered: {{center: {{contact.damping: 300}}, steps: "
                          "{{contact.damping: [100, {}]}}}}\n", count));
    EXPECT_NE(e.find("study.yaml:4:73: contact.damping: a count of"), std::string::npos) << e;
    EXPECT_NE(e.find("gives more than --max-jobs 1000000 jobs"), std::string::npos) << e;
  }
  e = error("  - centered: {center: {contact.damping: 300}, steps: {contact.damping: [100, 2.5]}}\n");
  EXPECT_NE(e.find("contact.damping: steps are [step, count] with a whole count >= 1"),
            std::string::npos)
      << e;
  // The limit follows --max-jobs.
  EXPECT_NE(error_of_text("study: x\ncase: cases/paper.yaml\nsweep:\n"
                          "  - grid: {contact.damping: {linspace: [100, 300, 11]}}\n", 10)
                .find("linspace gives 11 values, more than --max-jobs 10"),
            std::string::npos);
}

TEST_F(StudyFile, TimeseriesTakesKnownKeysAndChannels) {
  const std::string grid = "  - grid: {contact.damping: [100]}\n";
  const Study s = load_study(write(grid, "timeseries: {every: 5, channels: [torque_out, fn_w2_i8]}\n"));
  EXPECT_EQ(s.timeseries.every, 5);
  EXPECT_EQ(s.timeseries.channels, (std::vector<std::string>{"torque_out", "fn_w2_i8"}));
  std::string e = error(grid, "timeseries: {every: 100, channels: [bogus, torque_ot], evry: 2}\n");
  EXPECT_NE(e.find("study.yaml:3:37: timeseries.channels: unknown channel bogus\n"), std::string::npos) << e;
  EXPECT_NE(e.find("study.yaml:3:44: timeseries.channels: unknown channel torque_ot — did you mean "
                   "torque_out?"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("study.yaml:3:56: timeseries: unknown key evry (expected every or channels) — "
                   "did you mean every?"),
            std::string::npos)
      << e;
  e = error(grid, "timeseries: {every: 1.5, channels: t}\n");
  EXPECT_NE(e.find("study.yaml:3:21: timeseries.every: expected a whole number of steps >= 1, got "
                   "\"1.5\""),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("study.yaml:3:36: timeseries.channels: expected a list of channel names"),
            std::string::npos)
      << e;
  EXPECT_NE(error(grid, "timeseries: {every: 0}\n").find("timeseries.every: expected a whole number"),
            std::string::npos);
  EXPECT_NE(error(grid, "timeseries: 10\n").find("study.yaml:3:13: timeseries: expected {every:"),
            std::string::npos);
  // Sleeves that only some jobs have are known when the study sweeps their count.
  EXPECT_NE(error(grid, "timeseries: {channels: [force_ext_20]}\n").find("unknown channel force_ext_20"),
            std::string::npos);
  EXPECT_EQ(error("  - grid: {gearbox.sleeves: [16, 20]}\n", "timeseries: {channels: [force_ext_20]}\n"),
            "");
}

TEST_F(StudyFile, KeysWrittenTwiceAreRefusedWithBothPlaces) {
  std::string e = error_of_text(
      "study: x\ncase: cases/paper.yaml\nstudy: y\n"
      "sweep:\n  - grid: {contact.damping: [1], contact.damping: [2]}\n"
      "  - list: [{contact.damping: 1, contact.damping: 2}]\n"
      "  - random: {samples: 2, samples: 3, vary: {contact.damping: {uniform: [1, 2]}}}\n");
  for (const char* expect : {"s.yaml:3:1: duplicate key study (also at line 1, column 1)",
                             "s.yaml:5:34: duplicate key contact.damping (also at line 5, column 12)",
                             "s.yaml:6:33: duplicate key contact.damping (also at line 6, column 13)",
                             "s.yaml:7:26: duplicate key samples (also at line 7, column 14)"})
    EXPECT_NE(e.find(expect), std::string::npos) << expect << " not in: " << e;
  e = error_of_text("study: x\ncase: cases/paper.yaml\nset: {solver.dt: 1.0e-5, solver.dt: 2.0e-5}\n"
                    "sweep:\n  - grid: {contact.damping: [1]}\n");
  EXPECT_NE(e.find("s.yaml:3:26: duplicate key solver.dt (also at line 3, column 7)"),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find("duplicate key set"), std::string::npos) << e;
}

TEST_F(StudyFile, SetOfASectionCannotTouchSweptKeys) {
  EXPECT_NE(error("  - grid: {profile.points: [500, 600]}\n", "", {"profile={points: 700}"})
                .find("--set profile={points: 700}: profile.points is swept by the study; it "
                      "cannot also be set"),
            std::string::npos);
  EXPECT_EQ(error("  - grid: {profile.points: [500, 600]}\n", "", {"profile={fd_step: 1.0e-3}"}), "");
}

TEST_F(StudyFile, ADirectoryOrEmptyFileAsTheCaseIsNamedAsSuch) {
  fs::create_directory(dir_ / "dir");
  std::ofstream(dir_ / "empty.yaml") << "";
  const std::string sweep = "sweep:\n  - grid: {contact.damping: [1]}\n";
  EXPECT_NE(error_of_text("study: x\ncase: dir\n" + sweep)
                .find("s.yaml:2:7: case: cannot read the case file " + (dir_ / "dir").string() +
                      " (it is a directory)"),
            std::string::npos);
  EXPECT_NE(error_of_text("study: x\ncase: empty.yaml\n" + sweep)
                .find("empty.yaml: the file is empty, expected a map of case keys"),
            std::string::npos);
  try {
    load_study(dir_.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir_.string() + ": is a directory, expected a study file (YAML)");
  }
}

// Valid YAML beyond what cyclo reads is refused at once, with its place: an alias bomb (10
// levels of 10 aliases, 10^10 nodes from 850 bytes, which the duplicate-key check walked for
// minutes), an alias inside the node it names (a crash) and nesting deeper than 100 levels
// (past yaml-cpp's own limit it said "not valid YAML: bad file"). The files are in
// tests/fuzz/regressions, which the fuzz targets replay.
TEST(StudyYaml, AliasBombsCyclesAndDeepNestingAreRefusedWithTheirPlace) {
  const std::string dir = std::string(CYCLO_SOURCE_DIR) + "/tests/fuzz/regressions/";
  const std::pair<std::string, std::string> cases[] = {
      {"study_alias_bomb.yaml",
       ":13:47: the file's aliases stand for more than 1000000 values, lists and maps in all "
       "(this one for 111111); write the values out or use fewer aliases"},
      {"study_alias_cycle.yaml",
       ":5:11: an alias inside the node it names: the value would contain itself without end"},
      {"study_deep_nesting.yaml", ":4:107: lists and maps nested deeper than 100 levels"},
  };
  for (const auto& [file, expect] : cases) {
    try {
      load_study(dir + file);
      ADD_FAILURE() << file << " was read";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), dir + file + expect);
    }
    const auto o = test::run_cyclo("expand " + dir + file);
    EXPECT_EQ(o.code, 2) << file;
    EXPECT_EQ(o.out, "cyclo: error: " + dir + file + expect + "\n");
  }
}

TEST_F(StudyFile, AliasesWithinTheBoundsAreRead) {
  // One list of values for two keys.
  const Study s = load_study(write("  - zip: {contact.damping: &d [100, 200], contact.friction.mu: *d}\n"
                                   "  - grid: {profile.points: *d}\n"));
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 4u);
  EXPECT_EQ(j[1].value.contact.damping, 200);
  EXPECT_EQ(j[1].value.contact.friction.mu, 200);
  EXPECT_EQ(j[3].value.profile.points, 200);
}

TEST_F(StudyFile, SweepNumbersBeyondADoubleAreRefusedWithTheirPlace) {
  const std::string range = "that a double holds (0, or a magnitude from 4.9e-324 to 1.8e308)";
  std::string e = error("  - grid: {contact.damping: [300, 1.0e-5000]}\n");
  EXPECT_NE(e.find("study.yaml:4:35: contact.damping: expected a number " + range +
                   ", got \"1.0e-5000\""),
            std::string::npos)
      << e;
  e = error("  - grid: {contact.damping: {linspace: [1e-999, 300, 3]}}\n");
  EXPECT_NE(e.find("study.yaml:4:40: contact.damping: linspace expects three numbers " + range),
            std::string::npos)
      << e;
  e = error("  - list: [{solver.dt: 1e400}]\n");
  EXPECT_NE(e.find("study.yaml:4:24: solver.dt: expected a number " + range), std::string::npos) << e;
}

// A job keeps its id when cyclo gains case keys (left out of the identity at their
// default) and across the schema change: the ids of the schema-1 fixture and of the nightly
// study, as cyclo 0.1.0 named them, are what this cyclo computes. A job using a value whose
// meaning changed since is listed here with the reason, and must get a new id.
// ---- manufacturing errors: per-sleeve keys and the tolerance block ------------------------

TEST_F(StudyFile, ToleranceBlockDrawsEachSleeveWithinItsTolerance) {
  const std::string block =
      "  - tolerance:\n      samples: 200\n      seed: 11\n      distribution: {}\n"
      "      vary: {{gearbox.errors.sleeve_radius: 5.0e-6, gearbox.errors.eccentricity: 2.0e-6}}\n";
  const std::string extra = "set: {gearbox.output.hole_clearance: 1.0e-5}\n";
  for (const char* dist : {"uniform", "normal"}) {
    SCOPED_TRACE(dist);
    const Study s = load_study(write(fmt::format(fmt::runtime(block), dist), extra));
    const auto j = jobs(s);
    ASSERT_EQ(j.size(), 200u);
    EXPECT_EQ(s.swept_names(), (std::vector<std::string>{"gearbox.errors.sleeve_radius",
                                                         "gearbox.errors.eccentricity"}));
    // 3200 independent sleeve draws: every one within +-T; for a normal draw sigma = T/3
    // (cut at 3 sigma, which leaves sigma 1.3% lower), for a uniform one T/sqrt(3). The
    // sample's sigma is off by sqrt(1/(2n)) = 1.25% (1 sigma) of it: 6% is a 4.8-sigma bound,
    // a false alarm once in 10^6 seeds (and the seed is fixed).
    double sum = 0.0, square = 0.0;
    int n = 0;
    for (const Job& job : j) {
      const auto& v = job.value.gearbox.errors.sleeve_radius.values;
      ASSERT_EQ(v.size(), 16u);
      for (double x : v) {
        EXPECT_LE(std::abs(x), 5e-6);
        sum += x, square += x * x, ++n;
      }
      EXPECT_LE(std::abs(job.value.gearbox.errors.eccentricity), 2e-6);
    }
    const double sigma = std::sqrt(square / n - (sum / n) * (sum / n));
    const double expected = std::string(dist) == "normal" ? 5e-6 / 3 * 0.9865 : 5e-6 / std::sqrt(3.0);
    EXPECT_NEAR(sigma, expected, 0.06 * expected);
    EXPECT_NEAR(sum / n, 0.0, 5 * expected / std::sqrt(n));
    // The same study draws the same values (job_at rebuilds a job from its block and index).
    JobSequence seq(s);
    EXPECT_EQ(case_json(seq.job_at(j[7].block, j[7].local)), case_json(j[7].value));
  }
  // Another seed, other values; a per-sleeve key in a sweep list takes numbers only.
  const Study a = load_study(write(fmt::format(fmt::runtime(block), "uniform"), extra));
  const std::string other = "  - tolerance: {samples: 3, seed: 12, vary: {gearbox.errors.sleeve_radius: 5.0e-6}}\n";
  EXPECT_NE(case_json(jobs(load_study(write(other)))[0].value), case_json(jobs(a)[0].value));
}

TEST_F(StudyFile, PerSleeveKeysAndProfilesAreSweptAsNumbers) {
  // One value for every sleeve is a number: generators apply to it.
  const Study s = load_study(write("  - grid: {gearbox.errors.sleeve_radius: {linspace: [-2.0e-6, 2.0e-6, 3]}, "
                                   "load.torque: [-22, 22]}\n",
                                   "set: {gearbox.backlash.equidistant: 5.0e-6}\n"));
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 6u);
  EXPECT_EQ(j[0].value.gearbox.errors.sleeve_radius.at(9), -2e-6);
  EXPECT_EQ(j[0].value.load.torque.value, -22.0);
  // A list of sleeve values or a profile is set, not swept.
  const std::string e = error("  - list: [{gearbox.errors.sleeve_radial: [0, 1.0e-6]}]\n");
  EXPECT_NE(e.find("study.yaml:4:43: gearbox.errors.sleeve_radial: a sweep value of this key is "
                   "one number"),
            std::string::npos)
      << e;
  EXPECT_NE(error("  - list: [{load.torque: {sine: {mean: 1, amplitude: 1, frequency: 5}}}]\n")
                .find("load.torque: a sweep value of this key is one number"),
            std::string::npos);
  // A tolerance needs a key that holds a number or sleeve values, and a positive T.
  EXPECT_NE(error("  - tolerance: {samples: 3, vary: {profile.points: 5}}\n")
                .find("profile.points: a tolerance applies to a number or a per-sleeve list"),
            std::string::npos);
  EXPECT_NE(error("  - tolerance: {samples: 3, vary: {gearbox.errors.phase: -1}}\n")
                .find("expected a tolerance T > 0"),
            std::string::npos);
  EXPECT_NE(error("  - tolerance: {samples: 3, distribution: gauss, vary: {gearbox.errors.phase: 1.0e-4}}\n")
                .find("tolerance: distribution is uniform or normal"),
            std::string::npos);
}

// The plan's fast identity (CaseJsonWriter: the base's text with the swept values written
// in) is the case's own canonical JSON and id, also where the base holds a list of sleeve
// values and a profile, a swept sleeve value returns to the default (0, which leaves the
// identity) and a tolerance block draws a list per job.
TEST_F(StudyFile, TheStudysIdentityWriterIsEachJobsOwnIdWithSleevesAndProfiles) {
  const std::string extra =
      "set: {gearbox.backlash.equidistant: 5.0e-6, gearbox.output.hole_clearance: 1.0e-5,\n"
      "      gearbox.errors.sleeve_radial: [0, 1.0e-7, 0, 0, 2.0e-7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1.0e-7],\n"
      "      load.torque: {sine: {mean: 22, amplitude: 5, frequency: 30}}}\n";
  const std::string sweep =
      "  - grid: {gearbox.errors.sleeve_radius: [0.0, 1.0e-6], contact.damping: [100, 300]}\n"
      "  - list: [{gearbox.errors.sleeve_radial: 0.0}, {gearbox.errors.sleeve_radial: 1.0e-7}]\n"
      "  - tolerance: {samples: 3, seed: 4, vary: {gearbox.errors.sleeve_tangential: 2.0e-6}}\n";
  const Study s = load_study(write(sweep, extra));
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 9u);
  const CaseJsonWriter writer(s.base, s.swept);
  std::set<std::string> ids;
  for (const Job& job : j) {
    std::string identity, diff;
    writer.write(job.value, identity, diff);
    EXPECT_EQ(identity, case_json(job.value, true)) << job.index;
    EXPECT_EQ(writer.job_hash(job.value, identity), job_hash(job.value)) << job.index;
    ids.insert(job_hash(job.value));
  }
  EXPECT_EQ(ids.size(), j.size());  // every job differs from the others in some value
  // The base itself: its own text, nothing differs.
  std::string identity, diff;
  writer.write(s.base, identity, diff);
  EXPECT_EQ(identity, case_json(s.base, true));
  EXPECT_EQ(diff, "{}");
}

TEST(JobIdentity, PerSleeveFormsOfTheSameValuesAreOneJob) {
  auto with = [](const char* yaml) { return job_hash(parse_case(yaml, "case.yaml")); };
  const std::string one = with("gearbox: {backlash: {equidistant: 5.0e-6}, errors: {sleeve_radius: 1.0e-6}}");
  EXPECT_EQ(with("gearbox: {backlash: {equidistant: 5.0e-6}, errors: {sleeve_radius: [1.0e-6, 1.0e-6, "
                 "1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, "
                 "1.0e-6, 1.0e-6, 1.0e-6]}}"),
            one);
  EXPECT_NE(with("gearbox: {backlash: {equidistant: 5.0e-6}, errors: {sleeve_radius: 2.0e-6}}"), one);
  // Zeros in any form are the default, and leave the identity as cyclo 0.1.0 wrote it.
  const std::string nominal = job_hash(Case{});
  EXPECT_EQ(with("gearbox: {errors: {sleeve_radius: 0, sleeve_radial: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, "
                 "0, 0, 0, 0, 0], sleeve_tangential: -0.0, eccentricity: 0, phase: 0}}"),
            nominal);
  EXPECT_EQ(with("analysis: dynamic\nstatic: {input_angle: 0}"), nominal);
  EXPECT_NE(with("analysis: static"), nominal);
  // A list must have one value per sleeve: the key and the length are named.
  try {
    parse_case("gearbox: {errors: {sleeve_radial: [0, 1.0e-6, 0]}}", "case.yaml");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("case.yaml:1:35: gearbox.errors.sleeve_radial: expected one "
                                         "value for every sleeve or a list of gearbox.sleeves = 16 "
                                         "values (got 3 values)"),
              std::string::npos)
        << e.what();
  }
}

TEST(JobIdentity, IdsOfCycloZeroOneStay) {
  const fs::path src(CYCLO_SOURCE_DIR);
  auto ids_of = [](const Study& s) {
    std::map<long long, std::string> out;
    JobSequence seq(s);
    Job job;
    while (seq.next(job)) out[job.index] = job_hash(job.value);
    return out;
  };
  // The fixture: every id.
  std::set<std::string> fixture;
  for (const auto& [index, id] : ids_of(load_study((src / "tests/fixtures/schema1/study.yaml").string())))
    fixture.insert(id);
  std::set<std::string> stored;
  std::ifstream ids(src / "tests/fixtures/schema1/job_ids.txt");
  for (std::string line; std::getline(ids, line);) stored.insert(line);
  EXPECT_EQ(fixture, stored);
  // The nightly study: by index, but for the jobs whose meaning changed. Its ensemble made
  // 0.1.0's job i the first member (solver.perturbation 0) of design point i: job i M.
  const std::map<long long, std::string> changed_meaning = {
      {1, "profile.fd_precision: single computes all of eqs. 1 and 4-7 in float since issue 15, "
          "t +- h included"}};
  const Study nightly_study = load_study((src / "studies/nightly/nightly.yaml").string());
  const long long members = nightly_study.members();
  const auto now = ids_of(nightly_study);
  std::ifstream nightly(src / "tests/fixtures/nightly_job_ids.csv");
  int compared = 0;
  for (std::string line; std::getline(nightly, line);) {
    const long long index = std::stoll(line.substr(0, line.find(',')));
    const std::string id = line.substr(line.find(',') + 1);
    ASSERT_TRUE(now.count(index * members)) << index;
    if (changed_meaning.count(index))
      EXPECT_NE(now.at(index * members), id) << index << ": " << changed_meaning.at(index);
    else
      EXPECT_EQ(now.at(index * members), id) << "nightly job " << index;
    ++compared;
  }
  EXPECT_EQ(compared, 17);
}

// ensemble: {members: M, first: K}: every design point as M consecutive jobs, perturbation
// K..K+M-1 (MODEL.md §10); member 0 is the plain job, with its id.
TEST_F(StudyFile, EnsembleRunsEveryDesignPointAsItsMembers) {
  const Study s = load_study(write("  - grid: {contact.damping: [100, 200]}\n",
                                   "ensemble: {members: 3}\n"));
  EXPECT_EQ(s.swept_names(), (std::vector<std::string>{"contact.damping", "solver.perturbation"}));
  EXPECT_EQ(s.raw_size(), 6);
  const auto j = jobs(s);
  ASSERT_EQ(j.size(), 6u);
  for (size_t i = 0; i < j.size(); ++i) {
    EXPECT_EQ(j[i].value.contact.damping, i < 3 ? 100 : 200) << i;
    EXPECT_EQ(j[i].value.solver.perturbation, static_cast<int>(i % 3)) << i;
    EXPECT_EQ(j[i].point, static_cast<long long>(i / 3)) << i;
  }
  // Member 0 is the job of the study without an ensemble, by its id.
  const auto plain = jobs(load_study(write("  - grid: {contact.damping: [100, 200]}\n")));
  EXPECT_EQ(job_hash(j[0].value), job_hash(plain[0].value));
  EXPECT_EQ(job_hash(j[3].value), job_hash(plain[1].value));
  EXPECT_NE(job_hash(j[1].value), job_hash(j[0].value));
  // first: K shifts the members.
  const auto shifted = jobs(load_study(write("  - grid: {contact.damping: [100]}\n",
                                             "ensemble: {members: 2, first: 5}\n")));
  ASSERT_EQ(shifted.size(), 2u);
  EXPECT_EQ(shifted[0].value.solver.perturbation, 5);
  EXPECT_EQ(shifted[1].value.solver.perturbation, 6);
}

TEST_F(StudyFile, EnsembleRefusals) {
  struct Bad {
    std::string sweep, extra, expect;
  } cases[] = {
      {"  - grid: {solver.perturbation: [0, 1]}\n", "ensemble: {members: 2}\n",
       "ensemble: the sweep also sweeps solver.perturbation"},
      {"  - grid: {contact.damping: [1]}\n", "set: {solver.perturbation: 2}\nensemble: {members: 2}\n",
       "ensemble: solver.perturbation is also set to 2"},
      {"  - grid: {contact.damping: [1]}\n", "ensemble: {members: 1}\n",
       "study.yaml:3:21: ensemble.members: expected a whole number from 2 to 1001, got \"1\""},
      {"  - grid: {contact.damping: [1]}\n", "ensemble: {member: 3}\n",
       "ensemble: unknown key member (expected members or first) — did you mean members?"},
      {"  - grid: {contact.damping: [1]}\n", "ensemble: 3\n", "ensemble: expected {members: M"},
      {"  - grid: {contact.damping: [1]}\n", "ensemble: {members: 10, first: 995}\n",
       "reach solver.perturbation 1004, above its bound 1000"},
      {"  - grid: {solver.perturbation: [-1]}\n", "", "solver.perturbation: must be at least 0"},
  };
  for (const auto& bad : cases) {
    const std::string e = error(bad.sweep, bad.extra);
    EXPECT_NE(e.find(bad.expect), std::string::npos) << bad.extra << " gave: " << e;
  }
}
