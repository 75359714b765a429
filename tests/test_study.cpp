// Study files: expansion, generators, repeats, identity and refusals with their place.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "runner/errors.h"
#include "runner/study.h"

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
    EXPECT_NEAR(j[i].value.profile.fd_step, expect[i], 1e-15 * expect[i] * 4) << i;
    EXPECT_EQ(j[i].value.profile.points, 1000 * (i + 1));
  }
  EXPECT_EQ(j[0].value.profile.fd_step, 1e-4);  // ends are exact
  EXPECT_EQ(j[4].value.profile.fd_step, 1.0);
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
