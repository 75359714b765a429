#include "runner/ensemble.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "db/results.h"
#include "db/sqlite.h"

namespace cyclo {

EnsembleTable read_ensembles(ResultsDb& db, const std::string& study) {
  const std::optional<StudyRecord> record = db.study(study);
  if (!record) throw sql::Error(fmt::format("no study '{}'", study));
  EnsembleTable t;
  t.study = study;
  std::map<std::string, std::string> key_of_column;  // the design point's columns
  std::set<std::string> other = {"idx", "job", "status", "stale_metrics"};
  for (const auto& k : record->swept) {
    if (k == "solver.perturbation") {
      other.insert(parameter_column(k));
    } else {
      t.keys.push_back(k);
      key_of_column[parameter_column(k)] = k;
    }
  }
  auto q = db.connection().prepare(
      fmt::format("SELECT * FROM {} ORDER BY idx", sql::quote_identifier(study_view_name(study))));
  int status = -1, job = -1;
  std::vector<int> key_col(t.keys.size(), -1);
  std::vector<int> metric_col;
  for (int c = 0; c < q.columns(); ++c) {
    const std::string name = q.column_name(c);
    if (name == "status") status = c;
    if (name == "job") job = c;
    if (auto it = key_of_column.find(name); it != key_of_column.end()) {
      key_col[static_cast<size_t>(std::find(t.keys.begin(), t.keys.end(), it->second) -
                                  t.keys.begin())] = c;
    } else if (!other.count(name)) {
      t.metrics.push_back(name);
      metric_col.push_back(c);
    }
  }
  std::map<std::vector<std::string>, size_t> index;  // design point -> its place in points
  while (q.step()) {
    std::vector<PointValue> values;
    std::vector<std::string> texts;
    for (int c : key_col) {
      PointValue v;
      v.number = q.type(c) == SQLITE_INTEGER || q.type(c) == SQLITE_FLOAT;
      v.x = v.number ? q.real(c) : 0;
      v.text = q.is_null(c) ? "NULL" : q.text(c);
      texts.push_back(v.text);
      values.push_back(std::move(v));
    }
    auto [it, added] = index.emplace(texts, t.points.size());
    if (added) t.points.push_back({std::move(values), q.text(job), 0, 0, 0, {}});
    DesignPoint& p = t.points[it->second];
    ++p.members;
    const std::string s = q.text(status);
    p.done += s == "done";
    p.diverged += s == "diverged";
    for (size_t m = 0; m < metric_col.size(); ++m)
      if (!q.is_null(metric_col[m])) p.metrics[t.metrics[m]].push_back(q.real(metric_col[m]));
  }
  return t;
}

std::string describe_point(const EnsembleTable& t, const DesignPoint& p) {
  std::string out;
  for (size_t k = 0; k < t.keys.size(); ++k)
    out += fmt::format("{}{}={}", k ? ", " : "", t.keys[k], p.values[k].text);
  return out.empty() ? "(one design point)" : out;
}

}  // namespace cyclo
