// cyclo export --db FILE (--study NAME [--stats] [--format csv|json] | --timeseries JOB) [-o FILE]:
// a study's table or a job's stored time series, as a file for other tools.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>

#include "db/export.h"
#include "db/results.h"
#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/job.h"
#include "runner/output_file.h"

namespace cyclo {

namespace {

struct ExportArgs {
  std::string db;
  std::string study;
  std::string job;
  std::string format = "csv";
  std::string out;
  bool stats = false;
};

std::string study_table(ResultsDb& db, const ExportArgs& a) {
  if (!db.study(a.study)) {
    const auto names = db.study_names();
    throw InputError(
        fmt::format("{}: no study '{}' (studies: {})", a.db, a.study,
                    names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "))));
  }
  const TableFormat format = a.format == "json" ? TableFormat::json : TableFormat::csv;
  if (!a.stats) return export_study(db, a.study, format);
  std::optional<std::string> table = export_statistics(db, a.study, format);
  if (!table)
    throw InputError(fmt::format("{}: study '{}' has no members, so no statistics view (a study "
                                 "has them with ensemble: {{members: M}})",
                                 a.db, a.study));
  return *table;
}

std::string series_table(ResultsDb& db, const ExportArgs& a) {
  const auto ids = db.ids_with_prefix(a.job);
  if (ids.empty()) throw InputError(fmt::format("{}: no job id starts with '{}'", a.db, a.job));
  if (ids.size() > 1) {
    std::vector<std::string> shown;
    for (size_t i = 0; i < std::min<size_t>(ids.size(), 3); ++i)
      shown.push_back(ids[i].substr(0, 16));
    throw InputError(fmt::format(
        "{}: '{}' is ambiguous, {} job ids start with it ({}{}): give more digits", a.db, a.job,
        ids.size(), fmt::join(shown, ", "), ids.size() > 3 ? ", ..." : ""));
  }
  std::optional<std::string> csv = export_timeseries(db, ids[0]);
  if (!csv)
    throw InputError(
        fmt::format("{}: job {} has no stored time series (a study stores them when it "
                    "sets timeseries: {{every: N}})",
                    a.db, ids[0]));
  return *csv;
}

int run_export(const ExportArgs& a) {
  if (a.study.empty() == a.job.empty())
    throw InputError("give --study NAME (a study's table) or --timeseries JOB (a job's series)");
  refuse_output_over_database(a.out, a.db);
  std::string text;
  try {
    ResultsDb db(a.db, Access::read_only, engine_definitions());
    text = a.job.empty() ? study_table(db, a) : series_table(db, a);
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  write_output(a.out, text);
  return kExitOk;
}

}  // namespace

void setup_export(CLI::App& sub, Action& action) {
  auto a = std::make_shared<ExportArgs>();
  sub.add_option("--db", a->db, "Results database")->required()->check(database_name());
  auto* study = sub.add_option("--study", a->study, "Write this study's table: its view v_NAME");
  auto* series = sub.add_option("--timeseries", a->job,
                                "Write this job's stored time series as CSV (any unique prefix "
                                "of its id)")
                     ->type_name("JOB");
  auto* format = sub.add_option("--format", a->format, "csv (default) or json")
                     ->check(CLI::IsMember({"csv", "json"}));
  auto* stats = sub.add_flag("--stats", a->stats,
                             "With --study: its statistics over the members of each design "
                             "point (the view s_NAME)");
  stats->needs(study);
  study->excludes(series);
  format->excludes(series);
  sub.add_option("-o,--output", a->out, "Write here instead of standard output");
  sub.footer(
      "The table has one row per job (idx, job, status, one column per swept key with dots as\n"
      "'_', one per metric). CSV: a header row, NULL as an empty field. JSON: an array of\n"
      "objects, NULL as null. Numbers in shortest round-trip form: reading them back gives\n"
      "the stored bits (pandas: read_csv(..., float_precision='round_trip')). With --stats:\n"
      "one row per design point (members, done, diverged, per metric _n _mean _std _min _max\n"
      "_ci95; convergence_time's quartiles, converged_share).");
  sub.callback([&action, a] { action = [a] { return run_export(*a); }; });
}

}  // namespace cyclo
