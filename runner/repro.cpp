#include "runner/repro.h"

#include <omp.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <set>
#include <mutex>
#include <sstream>

#include "db/sqlite.h"
#include "engine/simulate.h"
#include "runner/case_file.h"
#include "runner/errors.h"
#include "runner/executor.h"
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
    if (!root.IsMap())
      throw InputError(path + ": expected a map METRIC: {rtol: X, atol: Y, margin: M}");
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
        throw InputError(fmt::format("{}: {}: expected a map {{rtol: X, atol: Y, margin: M}}",
                                     at(item.second), name));
      Tolerance tol;
      for (const auto& field : item.second) {
        const std::string k = field.first.Scalar();
        if (k != "rtol" && k != "atol" && k != "margin")
          throw InputError(fmt::format("{}: {}.{}: unknown key, expected rtol, atol or margin",
                                       at(field.first), name, k));
        const std::string& v = field.second.Scalar();
        double x = 0;
        const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
        if (!field.second.IsScalar() || r.ec != std::errc() || r.ptr != v.data() + v.size() ||
            !std::isfinite(x) || x < 0)
          throw InputError(fmt::format("{}: {}.{}: expected a finite number >= 0, got '{}'",
                                       at(field.second), name, k, v));
        if (k == "margin")
          tol.margin = x;
        else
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

Comparison compare(const Outcomes& stored, const Outcomes& now, const Tolerances& tol) {
  Comparison out;
  std::map<std::pair<std::string, std::string>, long long> skipped;  // (quantity, why)
  for (const auto& [id, s] : stored) {
    auto it = now.find(id);
    if (it == now.end()) {
      out.differences.push_back({id, s.index, "missing", s.status, "(no result)", std::nullopt});
      continue;
    }
    const JobOutcome& n = it->second;
    // A stored case that no longer hashes to its id was changed after it was stored.
    if (!s.case_diff.empty()) {
      const Case c = parse_case_diff(s.base_json, s.case_diff, "stored case of " + id);
      if (job_hash(c) != id)
        out.differences.push_back(
            {id, s.index, "case", "(its id)", "(a case that does not hash to it)", std::nullopt});
    }
    if (s.status != n.status)
      out.differences.push_back({id, s.index, "status", s.status, n.status, std::nullopt});
    if (s.fingerprint_method != n.fingerprint_method)
      ++skipped[{"series_fingerprint",
                 fmt::format("stored as {}, now {}", s.fingerprint_method, n.fingerprint_method)}];
    else if (s.series_fingerprint != n.series_fingerprint && tol.all.rtol == 0 && tol.all.atol == 0)
      out.differences.push_back({id, s.index, "series_fingerprint",
                                 s.series_fingerprint.substr(0, 16),
                                 n.series_fingerprint.substr(0, 16), std::nullopt});
    std::map<std::string, std::optional<double>> names = s.metrics;
    names.insert(n.metrics.begin(), n.metrics.end());
    for (const auto& [name, unused] : names) {
      auto a = s.metrics.find(name), b = n.metrics.find(name);
      auto va = s.versions.find(name), vb = n.versions.find(name);
      if (a != s.metrics.end() && b != n.metrics.end() && va != s.versions.end() &&
          vb != n.versions.end() && va->second != vb->second) {
        ++skipped[{name, fmt::format("stored under definition {}, now {}", va->second, vb->second)}];
        continue;
      }
      const std::optional<double> x = a == s.metrics.end() ? std::nullopt : a->second;
      const std::optional<double> y = b == n.metrics.end() ? std::nullopt : b->second;
      if (x.has_value() != y.has_value()) {
        out.differences.push_back({id, s.index, name, show(x), show(y), std::nullopt});
        continue;
      }
      if (!x || *x == *y || (std::isnan(*x) && std::isnan(*y))) continue;
      const Tolerance& t = is_exact_metric(name) ? Tolerance{} : tol.of(name);
      const double d = std::fabs(*y - *x);
      if (d <= t.atol + t.rtol * std::fabs(*x)) continue;
      out.differences.push_back({id, s.index, name, show(x), show(y),
                                 *x != 0 ? std::optional<double>(d / std::fabs(*x)) : std::nullopt});
    }
  }
  for (const auto& [key, jobs] : skipped) out.skipped.push_back({key.first, key.second, jobs});
  return out;
}

Outcomes sample(const Outcomes& all, long long k, unsigned long long seed) {
  if (k >= static_cast<long long>(all.size())) return all;
  // Rank the ids by a seeded hash of their bits: the same seed picks the same jobs.
  std::vector<std::pair<uint64_t, std::string>> ranked;
  for (const auto& [id, unused] : all) {
    uint64_t bits = 0;  // of its first 15 hex digits (ResultsDb::outcomes admits hashes only)
    std::from_chars(id.data(), id.data() + std::min<size_t>(id.size(), 15), bits, 16);
    ranked.emplace_back(splitmix64(seed ^ splitmix64(bits)), id);
  }
  std::sort(ranked.begin(), ranked.end());
  Outcomes out;
  for (long long i = 0; i < k; ++i) out[ranked[static_cast<size_t>(i)].second] = all.at(ranked[static_cast<size_t>(i)].second);
  return out;
}

namespace {

// The stored jobs as tasks, in id order.
class OutcomeSource : public TaskSource {
 public:
  explicit OutcomeSource(const Outcomes& jobs) : it_(jobs.begin()), end_(jobs.end()) {}
  std::optional<Task> next() override {
    for (;;) {
      std::pair<std::string, const JobOutcome*> job;
      {
        std::lock_guard lock(mutex_);
        if (it_ == end_) return std::nullopt;
        job = {it_->first, &it_->second};
        ++it_;
      }
      try {
        return Task{job.first,
                    parse_case_diff(job.second->base_json, job.second->case_diff,
                                    "stored case of " + job.first),
                    {}, false, false};
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex_);
        unreadable[job.first] = e.what();
      }
    }
  }
  std::map<std::string, std::string> unreadable;  // id -> why its stored case cannot be read

 private:
  std::mutex mutex_;
  Outcomes::const_iterator it_, end_;
};

}  // namespace

Outcomes rerun(const Outcomes& jobs, int threads) {
  OutcomeSource source(jobs);
  Outcomes out;
  std::mutex mutex;
  const std::atomic<bool> never{false};
  OpenMpExecutor(threads).run(
      source,
      [&](JobResult&& r) {
        JobOutcome o;
        o.index = jobs.at(r.id).index;
        o.status = status_name(r.status);
        o.series_fingerprint = r.series_fingerprint;
        o.fingerprint_method = engine_definitions().fingerprint.name;
        for (const MetricValue& m : r.metrics) o.metrics[m.name] = m.value, o.versions[m.name] = m.version;
        if (r.status == JobStatus::failed) o.status += ": " + r.failure_reason;
        std::lock_guard lock(mutex);
        out[r.id] = std::move(o);
      },
      never, {});
  for (const auto& [id, why] : source.unreadable) {
    JobOutcome& o = out[id];
    o.index = jobs.at(id).index;
    o.status = "failed: " + why;
  }
  return out;
}

std::string golden_text(const Outcomes& jobs, const std::string& study_file,
                        const std::vector<PointStatistics>& points) {
  std::vector<std::pair<long long, const std::string*>> order;
  for (const auto& [id, j] : jobs) order.emplace_back(j.index, &id);
  std::sort(order.begin(), order.end());
  std::string method;
  for (const auto& [id, j] : jobs) method = j.fingerprint_method;
  std::string out = fmt::format(
      "# cyclo golden reference (MODEL.md §9: bit-identical on every x86-64 machine)\n"
      "# study: {}\n"
      "# series fingerprint: {}\n"
      "# update with: cyclo repro --golden FILE --update\n"
      "job,index,quantity,value\n",
      study_file, method);
  for (const auto& [index, id] : order) {
    const JobOutcome& j = jobs.at(*id);
    out += fmt::format("{},{},status,{}\n", *id, index, j.status);
    out += fmt::format("{},{},series_fingerprint,{}\n", *id, index, j.series_fingerprint);
    // A metric of a later definition than the first is named with its version: name@2.
    for (const auto& [name, value] : j.metrics) {
      const auto v = j.versions.find(name);
      const std::string quantity =
          v != j.versions.end() && v->second > 1 ? fmt::format("{}@{}", name, v->second) : name;
      out += fmt::format("{},{},{},{}\n", *id, index, quantity, show(value));
    }
  }
  for (size_t k = 0; k < points.size(); ++k) {
    out += fmt::format("ensemble,{},first_job,{}\n", k, points[k].first_job);
    out += fmt::format("ensemble,{},members,{}\n", k, points[k].members);
    auto value = [](double x) { return show(std::isnan(x) ? std::nullopt : std::optional(x)); };
    for (const auto& [name, s] : points[k].metrics)
      out += fmt::format("ensemble,{0},{1}.n,{2}\nensemble,{0},{1}.mean,{3}\nensemble,{0},{1}.std,{4}\n",
                         k, name, s.n, value(s.mean), value(s.std));
  }
  return out;
}

Outcomes parse_golden(const std::string& text, const std::string& path, std::string* study_file,
                      std::vector<PointStatistics>* points) {
  Outcomes out;
  std::istringstream in(text);
  int line_no = 0;
  bool header = false;
  std::string method = "sha256-rows-1";  // golden files before the method was named
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.starts_with("# study: ")) *study_file = line.substr(9);
    if (line.starts_with("# series fingerprint: ")) method = line.substr(22);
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
    if (f.size() == 4 && f[0] == "ensemble") {
      if (points && !read_point_statistics(f[1], f[2], f[3], *points))
        throw InputError(fmt::format("{}:{}: expected ensemble,POINT,QUANTITY,VALUE (POINT a "
                                     "design point's number in order, QUANTITY first_job, "
                                     "members or METRIC.n|mean|std)",
                                     path, line_no));
      continue;
    }
    if (f.size() != 4 || f[0].size() != 64)
      throw InputError(fmt::format("{}:{}: expected job,index,quantity,value", path, line_no));
    long long index = -1;
    const auto r = std::from_chars(f[1].data(), f[1].data() + f[1].size(), index);
    if (r.ec != std::errc() || r.ptr != f[1].data() + f[1].size() || index < 0)
      throw InputError(fmt::format("{}:{}: index: expected a non-negative integer, got '{}'", path,
                                   line_no, f[1]));
    JobOutcome& j = out[f[0]];
    j.index = index;
    j.fingerprint_method = method;
    if (f[2] == "status") {
      j.status = f[3];
    } else if (f[2] == "series_fingerprint" || f[2] == "series_sha256") {
      j.series_fingerprint = f[3];
    } else {
      double x = 0;
      const auto v = std::from_chars(f[3].data(), f[3].data() + f[3].size(), x);
      if (f[3] != "NULL" && (v.ec != std::errc() || v.ptr != f[3].data() + f[3].size()))
        throw InputError(fmt::format("{}:{}: {}: expected a number or NULL, got '{}'", path, line_no, f[2], f[3]));
      const size_t at = f[2].find('@');
      const std::string name = f[2].substr(0, at);
      int version = 1;
      if (at != std::string::npos) {
        const auto r2 = std::from_chars(f[2].data() + at + 1, f[2].data() + f[2].size(), version);
        if (r2.ec != std::errc() || version < 1)
          throw InputError(fmt::format("{}:{}: {}: expected METRIC or METRIC@VERSION", path, line_no, f[2]));
      }
      j.metrics[name] = f[3] == "NULL" ? std::nullopt : std::optional<double>(x);
      j.versions[name] = version;
    }
  }
  if (study_file->empty()) throw InputError(path + ": no '# study: FILE' line");
  return out;
}

std::string report(const Comparison& c, size_t jobs, const Tolerances& tol) {
  std::string out;
  std::set<std::string> drifted;
  const auto& diffs = c.differences;
  if (!diffs.empty()) {
    out += fmt::format("{:<16}  {:>5}  {:<24}  {:>24}  {:>24}  {:>10}\n", "job", "index", "metric",
                       "stored", "now", "rel. diff");
    for (const auto& d : diffs) {
      out += fmt::format("{:<16}  {:>5}  {:<24}  {:>24}  {:>24}  {:>10}\n", d.job.substr(0, 16),
                         d.index, d.quantity, d.stored, d.now,
                         d.relative ? fmt::format("{:.3g}", *d.relative) : "");
      drifted.insert(d.job);
    }
  }
  for (const Skipped& s : c.skipped)
    out += fmt::format("not compared: {} of {} jobs ({})\n", s.quantity, s.jobs, s.why);
  const bool exact = tol.all.rtol == 0 && tol.all.atol == 0 && tol.metric.empty();
  const std::string how =
      exact ? "bit-identical" : fmt::format("within rtol {} atol {}", tol.all.rtol, tol.all.atol);
  const std::string but = c.skipped.empty() ? "" : " (but what is listed as not compared)";
  if (diffs.empty())
    out += fmt::format("repro: OK — {} jobs {}{}\n", jobs, how, but);
  else
    out += fmt::format(
        "repro: DRIFT — {} differences in {} of {} jobs (expected {}){}\n", diffs.size(),
        drifted.size(), jobs, how,
        exact ? ""
              : "; across machines or compilers, peak and peak-to-peak metrics of this chaotic "
                "signal agree only statistically");
  return out;
}

}  // namespace cyclo
