// cyclo status [--db FILE] [--study NAME]: how far the studies in a database have got.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "db/results.h"
#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"

namespace cyclo {

namespace {

struct StatusArgs {
  std::string db = "results.db";
  std::string study;
  int top = 5;
};

int run_status(const StatusArgs& a) {
  try {
    ResultsDb db(a.db, sql::Open::read_only);
    std::vector<std::string> names = db.study_names();
    if (!a.study.empty()) {
      if (std::find(names.begin(), names.end(), a.study) == names.end())
        throw InputError(fmt::format("{}: no study named '{}' (studies: {})", a.db, a.study,
                                     names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "))));
      names = {a.study};
    }
    if (names.empty()) fmt::print("{}: no studies yet\n", a.db);
    sql::Connection& c = db.connection();
    for (const auto& name : names) {
      auto counts = c.prepare(
          "SELECT j.status, COUNT(*), SUM(j.wall_time) FROM study_jobs sj JOIN jobs j ON j.id = sj.job "
          "WHERE sj.study = ?1 GROUP BY j.status");
      counts.bind(1, name);
      long long n[4] = {0, 0, 0, 0};
      double wall = 0;
      while (counts.step()) {
        const std::string s = counts.text(0);
        for (int i = 0; i < 4; ++i)
          if (s == status_name(static_cast<JobStatus>(i))) n[i] = counts.integer(1);
        wall += counts.real(2);
      }
      fmt::print("study {}: {} jobs — {} done, {} diverged, {} failed, {} pending ({:.1f} s of simulation)\n",
                 name, n[0] + n[1] + n[2] + n[3], n[1], n[2], n[3], n[0], wall);
      auto slowest = c.prepare(
          "SELECT sj.idx, j.id, j.wall_time, j.status FROM study_jobs sj JOIN jobs j ON j.id = sj.job "
          "WHERE sj.study = ?1 AND j.wall_time IS NOT NULL ORDER BY j.wall_time DESC, sj.idx LIMIT ?2");
      slowest.bind(1, name).bind(2, a.top);
      bool first = true;
      while (slowest.step()) {
        if (std::exchange(first, false)) fmt::print("  slowest:\n");
        fmt::print("    #{:<6} {}  {:8.2f} s  {}\n", slowest.integer(0), slowest.text(1).substr(0, 16),
                   slowest.real(2), slowest.text(3));
      }
      auto bad = c.prepare(
          "SELECT sj.idx, j.id, j.status, j.end_time, j.failure_reason FROM study_jobs sj "
          "JOIN jobs j ON j.id = sj.job WHERE sj.study = ?1 AND j.status IN ('failed', 'diverged') "
          "ORDER BY j.status DESC, sj.idx LIMIT ?2");
      bad.bind(1, name).bind(2, a.top * 4);
      first = true;
      while (bad.step()) {
        if (std::exchange(first, false)) fmt::print("  failed and diverged:\n");
        fmt::print("    #{:<6} {}  {:<8} t = {:<8} {}\n", bad.integer(0), bad.text(1).substr(0, 16),
                   bad.text(2), bad.is_null(3) ? "-" : fmt::format("{:.4g}", bad.real(3)), bad.text(4));
      }
    }
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  return kExitOk;
}

}  // namespace

void setup_status(CLI::App& sub, Action& action) {
  auto a = std::make_shared<StatusArgs>();
  sub.add_option("--db", a->db, "Results database (default results.db)")->check(database_name());
  sub.add_option("--study", a->study, "Only this study");
  sub.add_option("--top", a->top, "How many slowest jobs to list (default 5)")
      ->check(integer_in(0, 1'000'000));
  sub.footer("Counts per status for each study, the slowest jobs, the failed and diverged ones.");
  sub.callback([&action, a] { action = [a] { return run_status(*a); }; });
}

}  // namespace cyclo
