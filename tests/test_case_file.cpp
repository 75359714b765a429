// Case files: every key is read, traced and validated; bad input is refused with its place.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <string>

#include "runner/case_file.h"
#include "runner/errors.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

using namespace cyclo;

namespace {

const std::string kPaper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
const std::string kParametric =
    std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper_parametric.yaml";

// The message of the InputError that parsing `yaml` throws ("" if none).
std::string error_of(const std::string& yaml, std::vector<std::string> sets = {}) {
  try {
    CaseBuilder b;
    b.apply_map(YAML::Load(yaml), "case.yaml");
    for (const auto& s : sets) b.set_argument(s);
    b.check();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(CaseDefaults, AreValid) { EXPECT_TRUE(validate(Case{}).empty()); }

TEST(CaseFile, PaperFileIsTheDefaults) {
  const Case c = load_case(kPaper);
  EXPECT_EQ(case_json(c, false), case_json(Case{}, false));
}

TEST(CaseFile, ParametricFileDiffersInItsThreeKeys) {
  const Case c = load_case(kParametric);
  EXPECT_EQ(c.profile.discretization, Discretization::parametric);
  EXPECT_EQ(c.profile.curvature, CurvatureMethod::circle3);
  EXPECT_EQ(c.contact.damping, 200.0);
  Case expect;
  expect.profile.discretization = Discretization::parametric;
  expect.profile.curvature = CurvatureMethod::circle3;
  expect.contact.damping = 200.0;
  EXPECT_EQ(case_json(c), case_json(expect));
}

TEST(CaseFile, EveryKeyIsWrittenInBothCaseFiles) {
  // The case files document every key: a key added to case.h must be added to both.
  for (const std::string& file : {kPaper, kParametric}) {
    const YAML::Node root = YAML::LoadFile(file);
    for (const auto& key : case_keys()) {
      YAML::Node n;
      n.reset(root);
      size_t start = 0;
      bool found = true;
      for (;;) {
        size_t dot = key.find('.', start);
        std::string part = key.substr(start, dot - start);
        if (!n.IsMap() || !n[part]) {
          found = false;
          break;
        }
        n.reset(n[part]);  // (operator= would assign into the tree)
        if (dot == std::string::npos) break;
        start = dot + 1;
      }
      EXPECT_TRUE(found) << file << ": " << key;
    }
  }
}

TEST(CaseFile, SetOverridesWithYamlTypedValues) {
  const std::string sets[] = {"profile.points=600", "stiffness.k_max=1e9",
                              "profile.curvature=analytic", "metrics.window=[0.1, 0.2]"};
  const Case c = load_case(kPaper, sets);
  EXPECT_EQ(c.profile.points, 600);
  EXPECT_EQ(c.stiffness.k_max, 1e9);
  EXPECT_EQ(c.profile.curvature, CurvatureMethod::analytic);
  EXPECT_EQ(c.metrics.window[0], 0.1);
  EXPECT_EQ(c.metrics.window[1], 0.2);
}

TEST(CaseFile, DottedKeysWorkInsideFiles) {
  EXPECT_EQ(error_of("profile.points: 600\nsolver: {t_end: 0.1}\nmetrics.window: [0, 0.1]"), "");
}

TEST(CaseErrors, UnknownKeySuggestsTheNearestWithItsPlace) {
  const std::string e = error_of("profile:\n  point: 600\n");
  EXPECT_NE(e.find("case.yaml:2:3: unknown key profile.point — did you mean profile.points?"),
            std::string::npos)
      << e;
}

TEST(CaseErrors, UnknownSectionSuggestsTheSection) {
  const std::string e = error_of("profil:\n  points: 600\n");
  EXPECT_NE(e.find("case.yaml:1:1: unknown key profil — did you mean profile?"), std::string::npos)
      << e;
}

TEST(CaseErrors, WrongTypesNameWhatWasExpected) {
  EXPECT_NE(error_of("profile: {points: many}").find("profile.points: expected an integer, got "
                                                     "\"many\""),
            std::string::npos);
  EXPECT_NE(error_of("profile: {points: 10.5}").find("expected an integer"), std::string::npos);
  EXPECT_NE(error_of("contact: {law: hertzian}")
                .find("contact.law: expected one of impact | hunt_crossley | "
                      "lankarani_nikravesh | flores | kelvin_voigt"),
            std::string::npos);
  EXPECT_NE(error_of("metrics: {window: 0.3}").find("a list of two numbers"), std::string::npos);
  EXPECT_NE(error_of("gearbox: 3").find("expected a map of case keys under gearbox"),
            std::string::npos);
}

TEST(CaseErrors, OutOfRangeValuesAreRefusedAtTheirLine) {
  struct Bad {
    const char* yaml;
    const char* expect;
  } cases[] = {
      {"profile:\n  points: -5\n", "case.yaml:2:11: profile.points: must be at least 3 (got -5)"},
      {"profile:\n  points: 2\n", "profile.points: must be at least 3"},
      {"profile:\n  fd_step: 0\n", "case.yaml:2:12: profile.fd_step: must be greater than 0"},
      {"gearbox:\n  short_width: 1.0\n", "gearbox.short_width: must be less than 1"},
      {"gearbox:\n  short_width: 0\n", "gearbox.short_width: must be greater than 0"},
      {"gearbox:\n  backlash: {equidistant: -1e-4}\n",
       "gearbox.backlash.equidistant: must be at least 0"},
      {"gearbox:\n  sleeve_radius: 0.0132\n", "undercuts the profile"},
      {"gearbox:\n  backlash: {equidistant: 0.008}\n", "gearbox.backlash.equidistant: sleeve"},
      {"contact:\n  damping: .nan\n", "contact.damping: must be a finite number"},
      {"stiffness:\n  k_max: .inf\n", "stiffness.k_max: must be a finite number"},
      {"solver:\n  dt: 0\n", "solver.dt: must be greater than 0"},
      {"solver:\n  dt: -1e-5\n", "solver.dt: must be greater than 0"},
      {"solver:\n  t_end: 1e-6\n", "solver.t_end: must be at least 1e-05"},
      {"metrics:\n  window: [0.4, 0.7]\n", "metrics.window: must be [begin, end]"},
      {"bodies:\n  wheel: {mass: -1}\n", "bodies.wheel.mass: must be greater than 0"},
      {"contact:\n  search: exact\n  points: all\n",
       "case.yaml:3:11: contact.points: must be deepest with contact.search: exact (got all)"},
  };
  for (const auto& bad : cases) {
    const std::string e = error_of(bad.yaml);
    EXPECT_NE(e.find(bad.expect), std::string::npos) << bad.yaml << " gave: " << e;
  }
}

// bisection_tol: at least 1e-15 (finer halving stalls at adjacent doubles) and below a
// quarter of the mean parameter spacing, pi / (2 points), so that neighbours never coincide.
TEST(CaseErrors, BisectionToleranceIsBoundedByThePointSpacing) {
  EXPECT_NE(error_of("profile:\n  bisection_tol: 0.5\n")
                .find("case.yaml:2:18: profile.bisection_tol: must be less than pi / (2 "
                      "profile.points) = 0.000392699 (got 0.5)"),
            std::string::npos)
      << error_of("profile:\n  bisection_tol: 0.5\n");
  EXPECT_NE(error_of("profile:\n  bisection_tol: 1e-3\n").find("neighbouring points coincide"),
            std::string::npos);
  EXPECT_NE(error_of("profile:\n  bisection_tol: 1e-300\n")
                .find("profile.bisection_tol: must be at least 1e-15"),
            std::string::npos);
  EXPECT_NE(error_of("profile: {points: 100000, bisection_tol: 1e-4}")
                .find("pi / (2 profile.points) = 1.5708e-05"),
            std::string::npos);
  EXPECT_EQ(error_of("profile: {bisection_tol: 3.9e-4}"), "");
  EXPECT_EQ(error_of("profile: {bisection_tol: 1e-15}"), "");
  EXPECT_NE(error_of("{}", {"profile.bisection_tol=0.5"})
                .find("--set profile.bisection_tol=0.5: profile.bisection_tol: must be less than"),
            std::string::npos);
}

// The exact search finds one deepest point: with it, contact.points has one meaning.
TEST(CaseErrors, ExactSearchTakesTheDeepestPointOnly) {
  EXPECT_EQ(error_of("contact: {search: exact}"), "");
  EXPECT_EQ(error_of("contact: {search: exact, points: deepest}"), "");
  EXPECT_EQ(error_of("contact: {search: brute, points: all}"), "");
  EXPECT_NE(error_of("contact: {points: all}", {"contact.search=exact"})
                .find("contact.points: must be deepest with contact.search: exact"),
            std::string::npos);
}

TEST(CaseErrors, SetArgumentsAreNamedInMessages) {
  EXPECT_NE(error_of("{}", {"profile.points=-1"})
                .find("--set profile.points=-1: profile.points: must be at least 3"),
            std::string::npos);
  EXPECT_NE(error_of("{}", {"profile.pionts=5"}).find("did you mean profile.points?"),
            std::string::npos);
  EXPECT_NE(error_of("{}", {"profile.points"}).find("expected KEY=VALUE"), std::string::npos);
}

// A run counts its steps in a long: t_end / dt above 2^63 was undefined behaviour (dt =
// 1e-300 took one giant step). At most kMaxSteps = 1e10 steps, and for dopri5 t_end /
// dt_min too, its smallest step.
TEST(CaseErrors, StepCountsAboveTheMaximumAreRefusedNamingBothKeys) {
  EXPECT_EQ(kMaxSteps, 1e10);
  std::string e = error_of("solver: {t_end: 0.02}", {"solver.dt=1e-300"});
  EXPECT_NE(e.find("--set solver.dt=1e-300: solver.dt: solver.t_end / solver.dt = 2e+298 steps, "
                   "more than the 1e10 a run may take: a larger solver.dt or a shorter "
                   "solver.t_end (got dt = 1e-300, t_end = 0.02)"),
            std::string::npos)
      << e;
  e = error_of("solver:\n  t_end: 2\n  dt: 1.9e-10\n");
  EXPECT_NE(e.find("case.yaml:3:7: solver.dt: solver.t_end / solver.dt = 1.05e+10 steps"),
            std::string::npos)
      << e;
  EXPECT_EQ(error_of("solver: {t_end: 1, dt: 1.0000001e-10, integrator: rk4}"), "");
  e = error_of("solver: {integrator: dopri5, dt_min: 1.0e-12}");
  EXPECT_NE(e.find("case.yaml:1:38: solver.dt_min: solver.t_end / solver.dt_min = 5e+11 steps of "
                   "dopri5 at its smallest"),
            std::string::npos)
      << e;
  EXPECT_EQ(error_of("solver: {dt_min: 1.0e-12}"), "");  // a fixed step never goes below dt
  EXPECT_EQ(error_of("solver: {integrator: dopri5, dt_min: 1.0e-10}"), "");
}

// yaml-cpp refused 1e400 but read 1e-5000 as 0: both are beyond a double, and refused
// naming the key; 0 written as such and subnormal numbers are numbers.
TEST(CaseErrors, NumbersBeyondADoubleAreRefusedNamingTheKey) {
  const std::string range = "that a double holds (0, or a magnitude from 4.9e-324 to 1.8e308)";
  for (const char* v : {"1e-5000", "1e400", "-1e400", "+1e-400", "-2e-324"}) {
    const std::string e = error_of(fmt::format("contact:\n  damping: {}\n", v));
    EXPECT_NE(e.find(fmt::format("case.yaml:2:12: contact.damping: expected a number {}, got "
                                 "\"{}\"", range, v)),
              std::string::npos)
        << v << " gave: " << e;
  }
  std::string e = error_of("{}", {"contact.damping=1e-5000"});
  EXPECT_NE(e.find("--set contact.damping=1e-5000: contact.damping: expected a number " + range),
            std::string::npos)
      << e;
  e = error_of("stiffness: {k_min: 1e-999}");
  EXPECT_NE(e.find("stiffness.k_min: expected a number or null " + range), std::string::npos) << e;
  e = error_of("profile: {points: 1e-999}");
  EXPECT_NE(e.find("profile.points: expected an integer " + range), std::string::npos) << e;
  e = error_of("metrics: {window: [0, 1e-999]}");
  EXPECT_NE(e.find("metrics.window: expected a list of two numbers [begin, end] " + range),
            std::string::npos)
      << e;
  EXPECT_EQ(error_of("contact: {damping: 0e-5000}"), "");
  EXPECT_EQ(error_of("contact: {damping: 1e-320}"), "");
  EXPECT_EQ(error_of("contact: {damping: -0.0}"), "");
}

// Valid YAML beyond what cyclo reads is refused at once, with its place: an alias bomb (10
// levels of 10 aliases, 10^10 nodes once expanded), an alias inside the node it names (a
// tree without end) and nesting deeper than 100 levels (yaml-cpp said "bad file" past its
// own limit). The files are in tests/fuzz/regressions, which the fuzz targets replay.
TEST(CaseErrors, AliasBombsCyclesAndDeepNestingAreRefusedWithTheirPlace) {
  const std::string dir = std::string(CYCLO_SOURCE_DIR) + "/tests/fuzz/regressions/";
  const std::pair<std::string, std::string> cases[] = {
      {"case_alias_bomb.yaml",
       ":9:45: the file's aliases stand for more than 1000000 values, lists and maps in all "
       "(this one for 111111); write the values out or use fewer aliases"},
      {"case_alias_cycle.yaml",
       ":3:13: an alias inside the node it names: the value would contain itself without end"},
      {"case_deep_nesting.yaml", ":2:406: lists and maps nested deeper than 100 levels"},
  };
  for (const auto& [file, expect] : cases) {
    try {
      load_case(dir + file);
      ADD_FAILURE() << file << " was read";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), dir + file + expect);
    }
  }
  // The same in --set values.
  const std::string deep = std::string(101, '[') + std::string(101, ']');
  EXPECT_NE(error_of("{}", {"metrics.window=" + deep})
                .find("--set metrics.window=[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["),
            std::string::npos);
  EXPECT_NE(error_of("{}", {"metrics.window=" + deep})
                .find(": the value: lists and maps nested deeper than 100 levels"),
            std::string::npos)
      << error_of("{}", {"metrics.window=" + deep});
  EXPECT_NE(error_of("{}", {"profile=&a {points: *a}"})
                .find("the value: an alias inside the node it names"),
            std::string::npos);
  // 100 levels, and aliases standing for fewer nodes, are read.
  const std::string hundred = std::string(99, '[') + std::string(99, ']');
  EXPECT_NE(error_of("{}", {"metrics.window=" + hundred}).find("expected a list of two numbers"),
            std::string::npos);
  EXPECT_EQ(error_of("solver: {dt: &h 2.0e-5, dt_max: *h}"), "");
  // The command says the same, exit 2.
  const auto o = test::run_cyclo("profile " + dir + "case_alias_bomb.yaml -o /dev/null");
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(o.out, "cyclo: error: " + dir + "case_alias_bomb.yaml" + cases[0].second + "\n");
}

TEST(CaseErrors, MissingFileAndBadYamlAreInputErrors) {
  EXPECT_THROW(load_case("/nonexistent/case.yaml"), InputError);
  EXPECT_THROW(parse_case("profile: [1, 2", "bad.yaml"), InputError);
}

TEST(CaseErrors, KeysThatAreNotNamesAreRefusedWithTheirPlace) {
  EXPECT_NE(error_of("? [a, b]\n: 1\n").find("case.yaml:1:3: expected a key name, got a list"),
            std::string::npos)
      << error_of("? [a, b]\n: 1\n");
  const std::string e = error_of("profile:\n  ? {a: 1}\n  : 2\n");
  EXPECT_NE(e.find("case.yaml:2:5: expected a key name under profile, got a map"), std::string::npos)
      << e;
}

TEST(CaseErrors, CommandsRefuseKeysThatAreNotNames) {
  // Once an uncaught yaml-cpp conversion (exit 134).
  test::TempDir dir;
  std::ofstream(dir.file("k.yaml")) << "? [a, b]\n: 1\n";
  for (const char* command : {"simulate", "profile"}) {
    const auto o = test::run_cyclo(std::string(command) + " " + test::shell_quote(dir.file("k.yaml")));
    EXPECT_EQ(o.code, 2) << command << ": " << o.out;
    EXPECT_NE(o.out.find("k.yaml:1:3: expected a key name, got a list"), std::string::npos)
        << o.out;
  }
}

TEST(CaseErrors, KeysWrittenTwiceAreRefusedWithBothPlaces) {
  std::string e = error_of("profile: {points: 600, points: 700}\n");
  EXPECT_NE(e.find("case.yaml:1:24: duplicate key profile.points (also at line 1, column 11)"),
            std::string::npos)
      << e;
  e = error_of("profile: {points: 600}\nprofile.points: 700\n");
  EXPECT_NE(e.find("case.yaml:2:17: duplicate key profile.points (also at line 1, column 19)"),
            std::string::npos)
      << e;
  e = error_of("profile: {points: 600}\nprofile: {fd_step: 1.0e-3}\n");
  EXPECT_NE(e.find("case.yaml:2:1: duplicate key profile (also at line 1, column 1)"),
            std::string::npos)
      << e;
  // A later source overriding the file is no repeat.
  EXPECT_EQ(error_of("profile: {points: 600}\n", {"profile.points=700"}), "");
}

TEST(CaseErrors, QuotedNumbersAreStrings) {
  // --set profile.points='!!str 600' once set 600: a string is not a number.
  EXPECT_NE(error_of("{}", {"profile.points=!!str 600"})
                .find("--set profile.points=!!str 600: profile.points: expected an integer, "
                      "got the string \"600\""),
            std::string::npos);
  EXPECT_NE(error_of("contact:\n  damping: '300'\n")
                .find("case.yaml:2:12: contact.damping: expected a number, got the string \"300\""),
            std::string::npos);
  EXPECT_NE(error_of("stiffness: {k_max: \"null\"}").find("expected a number or null, got the "
                                                         "string \"null\""),
            std::string::npos);
  EXPECT_NE(error_of("metrics: {window: [0.1, '0.2']}").find("a list of two numbers"),
            std::string::npos);
  // Plain, explicitly typed and null values still read.
  EXPECT_EQ(error_of("profile: {points: !!int 600}\nstiffness: {k_max: null}\n"), "");
  EXPECT_EQ(error_of("{}", {"stiffness.k_max=null", "profile.curvature='analytic'"}), "");
}

TEST(CaseErrors, EmptyValuesArePlacedAtTheirKey) {
  const std::string e = error_of("profile:\n  points:\n");
  EXPECT_NE(e.find("case.yaml:2:3: profile.points: expected an integer, got nothing"),
            std::string::npos)
      << e;
}

TEST(CaseErrors, DirectoriesAndEmptyFilesAreNamedAsSuch) {
  test::TempDir dir;
  std::filesystem::create_directory(dir.file("cases"));
  std::ofstream(dir.file("empty.yaml")) << "";
  std::ofstream(dir.file("comments.yaml")) << "# nothing yet\n";
  auto message = [](const std::string& path) -> std::string {
    try {
      load_case(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message(dir.file("cases")), dir.file("cases") + ": is a directory, expected a case file (YAML)");
  EXPECT_EQ(message(dir.file("empty.yaml")),
            dir.file("empty.yaml") + ": the file is empty, expected a map of case keys");
  EXPECT_EQ(message(dir.file("comments.yaml")),
            dir.file("comments.yaml") + ": the file is empty, expected a map of case keys");
}

TEST(CaseFile, SetGivesASectionItsKeysAsInAFile) {
  const std::string sets[] = {"profile={points: 600, curvature: analytic}"};
  const Case c = load_case(kPaper, sets);
  EXPECT_EQ(c.profile.points, 600);
  EXPECT_EQ(c.profile.curvature, CurvatureMethod::analytic);
  EXPECT_NE(error_of("{}", {"profile={points: 2}"})
                .find("--set profile={points: 2}: profile.points: must be at least 3"),
            std::string::npos);
  EXPECT_NE(error_of("{}", {"profile={pionts: 600}"})
                .find("--set profile={pionts: 600}: unknown key profile.pionts — did you mean "
                      "profile.points?"),
            std::string::npos);
  // A section given a value is told what it takes; a name is never its own suggestion.
  const std::string e = error_of("{}", {"gearbox.backlash=5"});
  EXPECT_NE(e.find("--set gearbox.backlash=5: gearbox.backlash is a section: expected a map of "
                   "its keys (gearbox.backlash={equidistant: ...}) or a dotted key "
                   "(gearbox.backlash.equidistant=...), got \"5\""),
            std::string::npos)
      << e;
  EXPECT_EQ(suggest_key("profile"), "");
  EXPECT_EQ(suggest_key("profil"), "profile");
}

TEST(CaseIdentity, TypedValuesHashAlike) {
  // damping 300 and 300.0 are one case: values are converted to the key's type first.
  const Case a = parse_case("contact: {damping: 300}", "a");
  const Case b = parse_case("contact: {damping: 300.0}", "b");
  EXPECT_EQ(job_hash(a), job_hash(b));
  EXPECT_EQ(job_hash(a), job_hash(Case{}));
  EXPECT_EQ(job_hash(a).size(), 64u);
}

TEST(CaseIdentity, OutputSettingsAreNotPartOfIt) {
  Case a, b;
  b.output.every = 1000;
  EXPECT_EQ(job_hash(a), job_hash(b));
  b.contact.damping = 300.00000000000006;  // one ulp changes the job
  EXPECT_NE(job_hash(a), job_hash(b));
}

TEST(CaseIdentity, JsonRoundTripsEveryValue) {
  Case c;
  c.contact.damping = 0.1 + 0.2;  // needs all 17 digits
  c.stiffness.k_min = 12345.678;
  c.solver.integrator = Integrator::dopri5;
  const Case back = parse_case(case_json(c, false), "json");
  EXPECT_EQ(case_json(back, false), case_json(c, false));
  EXPECT_EQ(back.contact.damping, 0.1 + 0.2);
  EXPECT_EQ(key_json(c, "stiffness.k_max"), "null");
  EXPECT_EQ(key_json(c, "solver.integrator"), "\"dopri5\"");
  EXPECT_EQ(key_json(c, "metrics.window"), "[0.25,0.5]");
}
