// s_<study>: the rows of v_<study> grouped by design point (the swept keys other than
// solver.perturbation). Two passes in one statement: a window gives each row its design
// point's mean, the aggregate then sums the squared deviations from it (a sum of squares
// would lose a spread of 1e-7 of the value). Quartiles interpolate between order statistics
// numbered by row_number() (numpy's linear method). t(0.975, n - 1) comes from the table
// student_t, written here once per database from db/statistics.
#include "db/statistics_view.h"

#include <fmt/format.h>

#include <algorithm>

#include "db/sqlite.h"
#include "db/statistics.h"
#include "engine/case.h"

namespace cyclo {

namespace {

constexpr const char* kMember = "solver.perturbation";

std::string column_of(const std::string& key) {
  std::string c = key;
  std::replace(c.begin(), c.end(), '.', '_');
  return c;
}

std::string q(const std::string& name) {
  return sql::quote_identifier(name);
}

// The p-quantile of x among the rows of a design point whose ranks (0-based, NULLs last) are
// in `rank` and whose count of values is in `n`.
std::string quantile_sql(const std::string& x, const std::string& rank, const std::string& n,
                         double p) {
  const std::string pos = fmt::format("{} * (max({}) - 1)", p, n);
  const std::string lo = fmt::format("CAST({} * ({} - 1) AS INTEGER)", p, n);
  const std::string below = fmt::format("max(CASE WHEN {} = {} THEN {} END)", rank, lo, x);
  const std::string above =
      fmt::format("max(CASE WHEN {} = min({} + 1, {} - 1) THEN {} END)", rank, lo, n, x);
  return fmt::format("{0} + ({1} - CAST({1} AS INTEGER)) * ({2} - {0})", below, pos, above);
}

void ensure_student_t(sql::Connection& db) {
  db.exec(
      "CREATE TABLE IF NOT EXISTS student_t (\n"
      "  df INTEGER PRIMARY KEY,  -- degrees of freedom, n - 1\n"
      "  t975 REAL NOT NULL       -- t(0.975, df): the 95% confidence half-width is t975 s / "
      "sqrt(n)\n)");
  auto c = db.prepare("SELECT count(*) FROM student_t");
  c.step();
  if (c.integer(0) >= kMaxPerturbation) return;
  auto insert = db.prepare("INSERT OR REPLACE INTO student_t VALUES (?, ?)");
  for (int df = 1; df <= kMaxPerturbation; ++df) {
    insert.bind(1, df).bind(2, stats::t_quantile(0.975, df)).run();
  }
}

}  // namespace

std::string statistics_view_name(const std::string& study) {
  return "s_" + study;
}

std::string statistics_view_sql(const std::string& study, const std::vector<std::string>& swept,
                                const std::vector<std::string>& metrics) {
  std::vector<std::string> points;
  for (const auto& k : swept)
    if (k != kMember) points.push_back(q(column_of(k)));
  const std::string point_list = fmt::format("{}", fmt::join(points, ", "));
  const std::string partition = points.empty() ? "" : "PARTITION BY " + point_list;
  const bool has = [&](const char* m) {
    return std::find(metrics.begin(), metrics.end(), m) != metrics.end();
  }("convergence_time");

  std::string rows = point_list.empty() ? "status" : point_list + ", status";
  std::string groups = (point_list.empty() ? "" : point_list + ",\n    ") +
                       "count(*) AS members, sum(status = 'done') AS done, "
                       "sum(status = 'diverged') AS diverged";
  std::string out = (point_list.empty() ? "" : point_list + ",\n  ") + "members, done, diverged";
  for (const auto& m : metrics) {
    const std::string x = q(m), d = q("d_" + m), n = q(m + "_n");
    rows += fmt::format(",\n    {0}, {0} - avg({0}) OVER w AS {1}", x, d);
    groups += fmt::format(
        ",\n    count({0}) AS {2}, avg({0}) AS {3}, sqrt(sum({1} * {1}) / (count({0}) - 1)) AS "
        "{4}, min({0}) AS {5}, max({0}) AS {6}",
        x, d, n, q(m + "_mean"), q(m + "_std"), q(m + "_min"), q(m + "_max"));
    out += fmt::format(
        ",\n  {0}, {1}, {2}, {3}, {4},\n  {2} * (SELECT t975 FROM student_t WHERE df = {0} - 1) "
        "/ sqrt({0}) AS {5}",
        n, q(m + "_mean"), q(m + "_std"), q(m + "_min"), q(m + "_max"), q(m + "_ci95"));
  }
  if (has) {
    rows += fmt::format(
        ",\n    row_number() OVER ({} ORDER BY convergence_time NULLS LAST) - 1 AS ct_rank, "
        "count(convergence_time) OVER w AS ct_n",
        partition);
    const char* names[] = {"convergence_time_q1", "convergence_time_median", "convergence_time_q3"};
    const double ps[] = {0.25, 0.5, 0.75};
    for (int i = 0; i < 3; ++i) {
      groups += fmt::format(",\n    {} AS {}",
                            quantile_sql("convergence_time", "ct_rank", "ct_n", ps[i]), names[i]);
      out += fmt::format(", {}", names[i]);
    }
  }
  if (std::find(metrics.begin(), metrics.end(), "converged") != metrics.end()) {
    groups += ",\n    avg(converged) AS converged_share";
    out += ", converged_share";
  }
  return fmt::format(
      "CREATE VIEW {} AS\nWITH r AS (\n  SELECT\n    {}\n  FROM {}\n  WINDOW w AS ({})\n),\n"
      "g AS (\n  SELECT\n    {}\n  FROM r{}\n)\nSELECT\n  {}\nFROM g{}",
      q(statistics_view_name(study)), rows, q("v_" + study), partition, groups,
      point_list.empty() ? "" : "\n  GROUP BY " + point_list, out,
      point_list.empty() ? "" : "\nORDER BY " + point_list);
}

void refresh_statistics_view(sql::Connection& db, const std::string& study,
                             const std::vector<std::string>& swept,
                             const std::vector<std::string>& metrics) {
  const std::string view = statistics_view_name(study);
  const bool ensemble = std::find(swept.begin(), swept.end(), kMember) != swept.end();
  std::string stored;
  {
    auto s = db.prepare("SELECT type, sql FROM sqlite_schema WHERE name = ?");
    s.bind(1, view);
    if (s.step()) {
      if (s.text(0) != "view") return;  // someone's own table of that name: left alone
      stored = s.text(1);
    }
  }
  if (!ensemble) {
    if (!stored.empty()) db.exec("DROP VIEW " + q(view));
    return;
  }
  const std::string sql = statistics_view_sql(study, swept, metrics);
  if (stored == sql) return;
  ensure_student_t(db);
  if (!stored.empty()) db.exec("DROP VIEW " + q(view));
  db.exec(sql);
}

}  // namespace cyclo
