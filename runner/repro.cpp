#include "runner/repro.h"

#include <omp.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <set>
#include <sstream>

#include "db/sqlite.h"
#include "engine/simulate.h"
#include "runner/case_file.h"
#include "runner/errors.h"
#include "runner/job.h"
#include "runner/splitmix.h"
#include "runner/yaml_load.h"

namespace cyclo {

namespace {

std::string show(const std::optional<double>& v) { return v ? fmt::format("{}", *v) : "NULL"; }

}  // namespace

const Tolerance& Tolerances::of(const std::string& name) const {
  auto it = metric.find(name);
  return it == metric.end() ? all : it->second;
}

Tolerances load_tolerances(const std::string& path, Tolerance all) {
  Tolerances t{all, {}};
  if (path.empty()) return t;
  const std::string text = read_file(path);
  auto at = [&](const YAML::Node& node) {
    return fmt::format("{}:{}:{}", path, node.Mark().line + 1, node.Mark().column + 1);
  };
  try {
    const YAML::Node root = load_yaml(text);
    if (!root.IsMap()) throw InputError(path + ": expected a map METRIC: {rtol: X, atol: Y}");
    const auto names = metric_names();
    for (const auto& item : root) {
      const std::string name = item.first.Scalar();
      if (std::find(names.begin(), names.end(), name) == names.end())
        throw InputError(fmt::format("{}: '{}': not a metric; expected one of {}", at(item.first),
                                     name, fmt::join(names, ", ")));
      if (is_exact_metric(name))
        throw InputError(fmt::format("{}: {}: a count or flag, always compared exactly: remove it",
                                     at(item.first), name));
      if (!item.second.IsMap())
        throw InputError(fmt::format("{}: {}: expected a map {{rtol: X, atol: Y}}", at(item.second), name));
      Tolerance tol;
      for (const auto& field : item.second) {
        const std::string k = field.first.Scalar();
        if (k != "rtol" && k != "atol")
          throw InputError(fmt::format("{}: {}.{}: unknown key, expected rtol or atol", at(field.first), name, k));
        const std::string& v = field.second.Scalar();
        double x = 0;
        const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
        if (!field.second.IsScalar() || r.ec != std::errc() || r.ptr != v.data() + v.size() ||
            !std::isfinite(x) || x < 0)
          throw InputError(fmt::format("{}: {}.{}: expected a finite number >= 0, got '{}'",
                                       at(field.second), name, k, v));
        (k == "rtol" ? tol.rtol : tol.atol) = x;
      }
      t.metric[name] = tol;
    }
  } catch (const YAML::Exception& e) {
    throw InputError(fmt::format("{}:{}:{}: {}", path, e.mark.line + 1, e.mark.column + 1, yaml_problem(e)));
  }
  return t;
}

bool is_exact_metric(const std::string& name) {
  return name == "converged" || name == "steps" || name == "rejected_steps";
}

std::vector<Difference> compare(const Outcomes& stored, const Outcomes& now, const Tolerances& tol) {
  std::vector<Difference> out;
  for (const auto& [id, s] : stored) {
    auto it = now.find(id);
    if (it == now.end()) {
      out.push_back({id, s.index, "missing", s.status, "(no result)", std::nullopt});
      continue;
    }
    const JobOutcome& n = it->second;
    // A stored case that no longer hashes to its id was changed after it was stored.
    if (!s.case_json.empty() && job_hash(parse_case(s.case_json, "stored case of " + id)) != id)
      out.push_back({id, s.index, "case", "(its id)", "(a case that does not hash to it)", std::nullopt});
    if (s.status != n.status) out.push_back({id, s.index, "status", s.status, n.status, std::nullopt});
    if (s.series_sha256 != n.series_sha256 && tol.all.rtol == 0 && tol.all.atol == 0)
      out.push_back({id, s.index, "series_sha256", s.series_sha256.substr(0, 16),
                     n.series_sha256.substr(0, 16), std::nullopt});
    std::map<std::string, std::optional<double>> names = s.metrics;
    names.insert(n.metrics.begin(), n.metrics.end());
    for (const auto& [name, unused] : names) {
      auto a = s.metrics.find(name), b = n.metrics.find(name);
      const std::optional<double> x = a == s.metrics.end() ? std::nullopt : a->second;
      const std::optional<double> y = b == n.metrics.end() ? std::nullopt : b->second;
      if (x.has_value() != y.has_value()) {
        out.push_back({id, s.index, name, show(x), show(y), std::nullopt});
        continue;
      }
      if (!x || *x == *y || (std::isnan(*x) && std::isnan(*y))) continue;
      const Tolerance& t = is_exact_metric(name) ? Tolerance{} : tol.of(name);
      const double d = std::fabs(*y - *x);
      if (d <= t.atol + t.rtol * std::fabs(*x)) continue;
      out.push_back({id, s.index, name, show(x), show(y),
                     *x != 0 ? std::optional<double>(d / std::fabs(*x)) : std::nullopt});
    }
  }
  return out;
}

Outcomes load_outcomes(ResultsDb& db, const std::string& study) {
  sql::Connection& c = db.connection();
  Outcomes out;
  auto jobs = c.prepare(
      "SELECT j.id, j.status, coalesce(j.series_sha256, ''), j.case_json, "
      "coalesce(min(sj.idx), 0) FROM jobs j LEFT JOIN study_jobs sj ON sj.job = j.id "
      "WHERE j.status IN ('done', 'diverged') AND (?1 = '' OR j.id IN "
      "(SELECT job FROM study_jobs WHERE study = ?1)) GROUP BY j.id");
  jobs.bind(1, study);
  while (jobs.step()) {
    const std::string id = jobs.text(0);
    const bool hash = id.size() == 64 && std::all_of(id.begin(), id.end(), [](char ch) {
                        return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f');
                      });
    if (!hash)
      throw sql::Error(fmt::format(
          "{}: job id '{}' is not a job hash (64 hex digits): the database was changed by "
          "hand or is damaged",
          c.path(), id));
    out[id] = {jobs.integer(4), jobs.text(1), jobs.text(2), jobs.text(3), {}};
  }
  auto metrics = c.prepare("SELECT job, name, value FROM metrics");
  while (metrics.step()) {
    auto it = out.find(metrics.text(0));
    if (it != out.end()) it->second.metrics[metrics.text(1)] = metrics.optional_real(2);
  }
  return out;
}

Outcomes sample(const Outcomes& all, long long k, unsigned long long seed) {
  if (k >= static_cast<long long>(all.size())) return all;
  // Rank the ids by a seeded hash of their bits: the same seed picks the same jobs.
  std::vector<std::pair<uint64_t, std::string>> ranked;
  for (const auto& [id, unused] : all) {
    uint64_t bits = 0;  // of its first 15 hex digits (load_outcomes admits hashes only)
    std::from_chars(id.data(), id.data() + std::min<size_t>(id.size(), 15), bits, 16);
    ranked.emplace_back(splitmix64(seed ^ splitmix64(bits)), id);
  }
  std::sort(ranked.begin(), ranked.end());
  Outcomes out;
  for (long long i = 0; i < k; ++i) out[ranked[static_cast<size_t>(i)].second] = all.at(ranked[static_cast<size_t>(i)].second);
  return out;
}

Outcomes rerun(const Outcomes& jobs, int threads) {
  std::vector<const std::pair<const std::string, JobOutcome>*> list;
  for (const auto& j : jobs) list.push_back(&j);
  std::vector<JobOutcome> results(list.size());
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& [id, stored] = *list[i];
    JobOutcome& r = results[i];
    r.index = stored.index;
    try {
      const Case c = parse_case(stored.case_json, "stored case of " + id);
      const auto result = execute_job(id, c, {}, {});
      r.status = status_name(result->status);
      r.series_sha256 = result->series_sha256;
      for (const auto& [name, value] : result->metrics) r.metrics[name] = value;
      if (result->status == JobStatus::failed) r.status += ": " + result->failure_reason;
    } catch (const std::exception& e) {
      r.status = std::string("failed: ") + e.what();
    }
  }
  Outcomes out;
  for (size_t i = 0; i < list.size(); ++i) out[list[i]->first] = std::move(results[i]);
  return out;
}

std::string golden_text(const Outcomes& jobs, const std::string& study_file) {
  std::vector<std::pair<long long, const std::string*>> order;
  for (const auto& [id, j] : jobs) order.emplace_back(j.index, &id);
  std::sort(order.begin(), order.end());
  std::string out = fmt::format(
      "# cyclo golden reference (MODEL.md §9: bit-identical on every x86-64 machine)\n"
      "# study: {}\n"
      "# update with: cyclo repro --golden FILE --update\n"
      "job,index,quantity,value\n",
      study_file);
  for (const auto& [index, id] : order) {
    const JobOutcome& j = jobs.at(*id);
    out += fmt::format("{},{},status,{}\n", *id, index, j.status);
    out += fmt::format("{},{},series_sha256,{}\n", *id, index, j.series_sha256);
    for (const auto& [name, value] : j.metrics) out += fmt::format("{},{},{},{}\n", *id, index, name, show(value));
  }
  return out;
}

Outcomes parse_golden(const std::string& text, const std::string& path, std::string* study_file) {
  Outcomes out;
  std::istringstream in(text);
  int line_no = 0;
  bool header = false;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.starts_with("# study: ")) *study_file = line.substr(9);
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      if (line != "job,index,quantity,value")
        throw InputError(fmt::format("{}:{}: expected the header job,index,quantity,value", path, line_no));
      header = true;
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    if (f.size() != 4 || f[0].size() != 64)
      throw InputError(fmt::format("{}:{}: expected job,index,quantity,value", path, line_no));
    long long index = -1;
    const auto r = std::from_chars(f[1].data(), f[1].data() + f[1].size(), index);
    if (r.ec != std::errc() || r.ptr != f[1].data() + f[1].size() || index < 0)
      throw InputError(fmt::format("{}:{}: index: expected a non-negative integer, got '{}'", path,
                                   line_no, f[1]));
    JobOutcome& j = out[f[0]];
    j.index = index;
    if (f[2] == "status") {
      j.status = f[3];
    } else if (f[2] == "series_sha256") {
      j.series_sha256 = f[3];
    } else {
      double x = 0;
      const auto v = std::from_chars(f[3].data(), f[3].data() + f[3].size(), x);
      if (f[3] != "NULL" && (v.ec != std::errc() || v.ptr != f[3].data() + f[3].size()))
        throw InputError(fmt::format("{}:{}: {}: expected a number or NULL, got '{}'", path, line_no, f[2], f[3]));
      j.metrics[f[2]] = f[3] == "NULL" ? std::nullopt : std::optional<double>(x);
    }
  }
  if (study_file->empty()) throw InputError(path + ": no '# study: FILE' line");
  return out;
}

std::string report(const std::vector<Difference>& diffs, size_t jobs, const Tolerances& tol) {
  std::string out;
  std::set<std::string> drifted;
  if (!diffs.empty()) {
    out += fmt::format("{:<16}  {:>5}  {:<24}  {:>24}  {:>24}  {:>10}\n", "job", "index", "metric", "stored", "now", "rel. diff");
    for (const auto& d : diffs) {
      out += fmt::format("{:<16}  {:>5}  {:<24}  {:>24}  {:>24}  {:>10}\n", d.job.substr(0, 16), d.index, d.quantity,
                         d.stored, d.now, d.relative ? fmt::format("{:.3g}", *d.relative) : "");
      drifted.insert(d.job);
    }
  }
  const bool exact = tol.all.rtol == 0 && tol.all.atol == 0 && tol.metric.empty();
  const std::string how = exact ? "bit-identical" : fmt::format("within rtol {} atol {}", tol.all.rtol, tol.all.atol);
  if (diffs.empty())
    out += fmt::format("repro: OK — {} jobs {}\n", jobs, how);
  else
    out += fmt::format("repro: DRIFT — {} differences in {} of {} jobs (expected {}){}\n", diffs.size(),
                       drifted.size(), jobs, how,
                       exact ? "" : "; across machines or compilers, peak and peak-to-peak metrics of this chaotic signal agree only statistically");
  return out;
}

}  // namespace cyclo
