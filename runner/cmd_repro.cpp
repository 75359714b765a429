// cyclo repro: re-run stored jobs (or compare two databases, or a fresh run with the
// golden file) and report every metric that changed. Exit 0 when all match, 1 on drift.
#include <omp.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "db/sqlite.h"
#include "runner/case_file.h"
#include "runner/commands.h"
#include "runner/ensemble.h"
#include "runner/equivalence.h"
#include "runner/errors.h"
#include "runner/job.h"
#include "runner/output_file.h"
#include "runner/repro.h"
#include "runner/runner.h"

namespace cyclo {

namespace {

struct ReproArgs {
  std::string db, study, against, golden, tolerances;
  long long sample = 0;
  unsigned long long seed = 0;
  double rtol = 0, atol = 0;
  int threads = 0;
  bool update = false;
  bool statistical = false;
};

// Runs the golden file's study (resuming in `db_path` when given, else in a temporary
// database) and returns its outcomes, and in `points` the statistics of its design points
// when it has members.
Outcomes run_golden_study(const std::string& study_file, const std::string& db_path, int threads,
                          std::vector<PointStatistics>& points) {
  std::string path = db_path;
  std::filesystem::path tmp;
  if (path.empty()) {
    char dir[] = "/tmp/cyclo-repro-XXXXXX";
    if (!mkdtemp(dir)) throw InputError("cannot create a temporary directory");
    tmp = dir;
    path = (tmp / "golden-run.db").string();
  }
  const Study s = load_study(study_file);
  Outcomes now;
  {
    ResultsDb db(path, Access::create, engine_definitions());
    RunOptions o;
    o.threads = threads;
    std::atomic<bool> stop{false};
    const RunSummary r = run_study(s, db, o, stop);
    if (r.storage_error) throw InputError(*r.storage_error);
    now = db.outcomes(s.name);
    if (s.ensemble.members > 0) points = point_statistics(read_ensembles(db, s.name));
  }
  std::error_code ec;
  if (!tmp.empty()) std::filesystem::remove_all(tmp, ec);  // a leftover in /tmp is harmless
  return now;
}

// A misspelt --study would otherwise compare nothing and pass.
void require_study(ResultsDb& db, const std::string& study) {
  if (study.empty() || db.study(study)) return;
  const auto names = db.study_names();
  throw InputError(fmt::format("{}: no study '{}' (studies: {})", db.path(), study,
                               names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "))));
}

// An option's value: all of `text` a T that `ok` accepts (CLI11 would take -1 for an
// unsigned seed as 2^64 - 1, and NaN as a tolerance that lets everything pass); integers
// that fit a long long use integer_in instead.
template <class T, class Ok>
CLI::Validator number_check(const char* expected, Ok ok) {
  return CLI::Validator(
      [expected, ok](std::string& text) -> std::string {
        T x{};
        const auto r = std::from_chars(text.data(), text.data() + text.size(), x);
        if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !ok(x))
          return fmt::format("expected {}, got '{}'", expected, text);
        return "";
      },
      "");
}

int run_repro(const ReproArgs& a) {
  const int threads = a.threads > 0 ? a.threads : omp_get_num_procs();
  const Tolerances tol = load_tolerances(a.tolerances, {a.rtol, a.atol, std::nullopt});
  Outcomes stored, now;
  try {
    if (!a.golden.empty()) {
      std::string study_file;
      std::vector<PointStatistics> stored_points, points;
      stored = parse_golden(read_file(a.golden), a.golden, &study_file, &stored_points);
      if (stored.empty() && !a.update) throw InputError(a.golden + ": no jobs to compare with");
      if (a.statistical && stored_points.empty())
        throw InputError(a.golden + ": no ensemble statistics to compare with (its study has no "
                                    "ensemble: {members: M}, or the file is older: --update it)");
      const auto dir = std::filesystem::path(a.golden).parent_path();
      now = run_golden_study((dir / study_file).lexically_normal().string(), a.db, threads, points);
      if (a.statistical) {
        bool equivalent = false;
        fmt::print("{}", equivalence_report(stored_points, points, tol, &equivalent));
        return equivalent ? kExitOk : kExitDrift;
      }
      if (a.update) {
        fmt::print("{}", report(compare(stored, now, {}), stored.size(), {}));
        for (const auto& [id, j] : now)
          if (!stored.count(id)) fmt::print("new job {} (index {})\n", id.substr(0, 16), j.index);
        write_output(a.golden, golden_text(now, study_file, points));
        fmt::print("updated {} ({} jobs)\n", a.golden, now.size());
        return kExitOk;
      }
    } else if (!a.against.empty()) {
      if (a.db.empty()) throw InputError("--against OLD needs --db NEW");
      ResultsDb old_db(a.against, Access::read_only, engine_definitions()),
          new_db(a.db, Access::read_only, engine_definitions());
      require_study(old_db, a.study);
      require_study(new_db, a.study);
      stored = old_db.outcomes(a.study);
      now = new_db.outcomes(a.study);
      // Compare the jobs both hold; the others are listed, not counted as drift.
      long long only_old = 0, only_new = 0;
      for (auto it = stored.begin(); it != stored.end();)
        if (!now.count(it->first)) ++only_old, it = stored.erase(it);
        else ++it;
      for (const auto& [id, j] : now) only_new += !stored.count(id);
      if (only_old || only_new)
        spdlog::info("{} jobs only in {}, {} only in {}: not compared", only_old, a.against, only_new, a.db);
      if (stored.empty())
        throw InputError(fmt::format("{} and {}: no finished jobs in common{}, nothing compared",
                                     a.against, a.db, a.study.empty() ? "" : " in study " + a.study));
    } else {
      if (a.db.empty()) throw InputError("give --db FILE (to re-run its jobs), --golden FILE, or --db NEW --against OLD");
      ResultsDb db(a.db, Access::read_only, engine_definitions());
      require_study(db, a.study);
      stored = sample(db.outcomes(a.study), a.sample > 0 ? a.sample : 1LL << 62, a.seed);
      if (stored.empty()) throw InputError(fmt::format("{}: no finished jobs{} to re-run", a.db,
                                                       a.study.empty() ? "" : " in study " + a.study));
      spdlog::info("re-running {} jobs on {} threads", stored.size(), threads);
      now = rerun(stored, threads);
    }
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  const Comparison c = compare(stored, now, tol);
  fmt::print("{}", report(c, stored.size(), tol));
  return c.differences.empty() ? kExitOk : kExitDrift;
}

}  // namespace

void setup_repro(CLI::App& sub, Action& action) {
  auto a = std::make_shared<ReproArgs>();
  sub.add_option("--db", a->db, "Database whose jobs are re-run (or NEW with --against, or where --golden runs)")
      ->check(database_name());
  sub.add_option("--study", a->study, "Only the jobs of this study");
  sub.add_option("--sample", a->sample, "Re-run only K jobs, picked reproducibly by --seed")
      ->type_name("K")
      ->check(integer_in(1, 1LL << 62));
  const auto tolerance = number_check<double>(
      "a finite number >= 0", [](double x) { return std::isfinite(x) && x >= 0; });
  sub.add_option("--seed", a->seed, "Seed of --sample (default 0)")
      ->type_name("S")
      ->check(number_check<unsigned long long>("a whole number >= 0", [](auto) { return true; }));
  sub.add_option("--rtol", a->rtol, "Relative tolerance (default 0: bit-identical)")
      ->check(tolerance);
  sub.add_option("--atol", a->atol, "Absolute tolerance (default 0)")->check(tolerance);
  sub.add_option("--tolerances", a->tolerances, "YAML file of per-metric tolerances: METRIC: {rtol: X, atol: Y}");
  sub.add_option("--against", a->against, "Compare --db with this database by job id; run nothing")
      ->type_name("OLD")
      ->check(database_name());
  sub.add_option("--golden", a->golden, "Run the study named in this golden file and compare with it");
  auto* update = sub.add_flag("--update", a->update,
                              "With --golden: rewrite the golden file from the fresh run, "
                              "printing what changed");
  sub.add_flag("--statistical", a->statistical,
               "With --golden: pass when the fresh run's ensembles are equivalent to the golden "
               "file's (for builds that cannot agree in bits)")
      ->excludes(update);
  sub.add_option("-j,--jobs", a->threads, "Simulations at a time (default: the number of cores)")
      ->check(integer_in(1, 1024));
  sub.footer(
      "Re-runs stored jobs from their stored resolved cases (not today's YAML) and compares every\n"
      "metric and the series hash; by default they must be bit-identical (MODEL.md §9). Status,\n"
      "counts and flags (converged, steps, rejected_steps) always compare exactly; NULL equals NULL.\n"
      "With --statistical the golden study's ensembles are compared instead: every metric's\n"
      "90% Welch interval of the difference of the means must lie within +-margin (two\n"
      "one-sided tests at alpha 0.05; margin from --tolerances METRIC: {margin: M}, default 5\n"
      "standard deviations of the golden members + 1e-9 of the mean).\n"
      "Exit 0 when everything matches, 1 on drift, 2 on bad input.");
  sub.callback([&action, a] { action = [a] { return run_repro(*a); }; });
}

}  // namespace cyclo
