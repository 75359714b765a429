// cyclo status [--db FILE] [--study NAME]: how far the studies in a database have got.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "db/results.h"
#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/job.h"

namespace cyclo {

namespace {

struct StatusArgs {
  std::string db = "results.db";
  std::string study;
  int top = 5;
};

int run_status(const StatusArgs& a) {
  try {
    ResultsDb db(a.db, Access::read_only, engine_definitions());
    std::vector<std::string> names = db.study_names();
    if (!a.study.empty()) {
      if (std::find(names.begin(), names.end(), a.study) == names.end())
        throw InputError(fmt::format("{}: no study named '{}' (studies: {})", a.db, a.study,
                                     names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "))));
      names = {a.study};
    }
    if (names.empty()) fmt::print("{}: no studies yet\n", a.db);
    auto when = [](const std::optional<double>& t) {
      return t ? fmt::format("{:.4g}", *t) : std::string("-");
    };
    for (const auto& name : names) {
      const StatusCounts n = db.counts(name);
      fmt::print("study {}: {} jobs — {} done, {} diverged, {} failed, {} pending ({:.1f} s of "
                 "simulation)\n",
                 name, n.pending + n.done + n.diverged + n.failed, n.done, n.diverged, n.failed,
                 n.pending, n.wall_time);
      const auto running = db.running(name);
      if (!running.empty()) fmt::print("  running:\n");
      for (const JobLine& j : running)
        fmt::print("    #{:<6} {}  held by {} (heartbeat {:.0f} s ago)\n", j.index,
                   j.id.substr(0, 16), j.reason, j.wall_time.value_or(0));
      const auto slowest = db.slowest(name, a.top);
      if (!slowest.empty()) fmt::print("  slowest:\n");
      for (const JobLine& j : slowest)
        fmt::print("    #{:<6} {}  {:8.2f} s  {}\n", j.index, j.id.substr(0, 16),
                   j.wall_time.value_or(0), j.status);
      const auto bad = db.failures(name, a.top * 4);
      if (!bad.empty()) fmt::print("  failed and diverged:\n");
      for (const JobLine& j : bad)
        fmt::print("    #{:<6} {}  {:<8} t = {:<8} {}\n", j.index, j.id.substr(0, 16), j.status,
                   when(j.end_time), j.reason);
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
  sub.footer("Counts per status for each study, the jobs running now (and which process holds\n"
             "them), the slowest jobs, the failed and diverged ones.");
  sub.callback([&action, a] { action = [a] { return run_status(*a); }; });
}

}  // namespace cyclo
