#include "runner/equivalence.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <limits>

#include "runner/repro.h"

namespace cyclo {

namespace {

constexpr double kAlpha = 0.05;

bool number(const std::string& text, double& x) {
  if (text == "NULL") {
    x = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  const auto r = std::from_chars(text.data(), text.data() + text.size(), x);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

std::string summary_text(const stats::Summary& s) {
  return s.n >= 2 ? fmt::format("{:.6g} ± {:.2g} ({})", s.mean, s.std, s.n)
                  : fmt::format("{:.6g} ({})", s.mean, s.n);
}

}  // namespace

std::vector<PointStatistics> point_statistics(const EnsembleTable& t) {
  std::vector<PointStatistics> out;
  for (const DesignPoint& p : t.points) {
    PointStatistics s{p.first_job, p.members, {}};
    for (const auto& [name, values] : p.metrics) s.metrics[name] = stats::summarize(values);
    out.push_back(std::move(s));
  }
  return out;
}

bool read_point_statistics(const std::string& point, const std::string& quantity,
                           const std::string& value, std::vector<PointStatistics>& points) {
  size_t k = 0;
  const auto r = std::from_chars(point.data(), point.data() + point.size(), k);
  if (r.ec != std::errc() || r.ptr != point.data() + point.size() || k > points.size())
    return false;  // points come in order
  if (k == points.size()) points.emplace_back();
  PointStatistics& p = points[k];
  if (quantity == "first_job") {
    p.first_job = value;
    return value.size() == 64;
  }
  double x = 0;
  if (!number(value, x)) return false;
  if (quantity == "members") {
    p.members = static_cast<long long>(x);
    return true;
  }
  const size_t dot = quantity.rfind('.');
  if (dot == std::string::npos) return false;
  stats::Summary& s = p.metrics[quantity.substr(0, dot)];
  const std::string field = quantity.substr(dot + 1);
  if (field == "n")
    s.n = static_cast<long long>(x);
  else if (field == "mean")
    s.mean = x;
  else if (field == "std")
    s.std = x;
  else
    return false;
  return true;
}

double default_margin(const stats::Summary& golden) {
  const double spread = std::isnan(golden.std) ? 0 : golden.std;
  return kDefaultMarginStds * spread + 1e-9 * std::fabs(golden.mean);
}

std::string equivalence_report(const std::vector<PointStatistics>& golden,
                               const std::vector<PointStatistics>& now, const Tolerances& tol,
                               bool* equivalent) {
  std::string rows;
  long long tests = 0, failed = 0;
  auto fail = [&](size_t k, const std::string& job, const std::string& metric,
                  const std::string& what) {
    ++failed;
    rows += fmt::format("{:>5}  {:<16}  {:<26}  {}\n", k, job.substr(0, 16), metric, what);
  };
  for (size_t k = 0; k < golden.size(); ++k) {
    const PointStatistics& g = golden[k];
    if (k >= now.size() || now[k].first_job != g.first_job) {
      fail(k, g.first_job, "(design point)",
           "not in the fresh run: the study changed; update the golden file");
      continue;
    }
    for (const auto& [metric, gs] : g.metrics) {
      ++tests;
      const auto it = now[k].metrics.find(metric);
      const stats::Summary ns = it == now[k].metrics.end() ? stats::Summary{} : it->second;
      if (gs.n == 0 || ns.n == 0) {
        if (gs.n != ns.n)
          fail(k, g.first_job, metric, fmt::format("golden {} values, now {}", gs.n, ns.n));
        continue;
      }
      const double margin = tol.of(metric).margin.value_or(default_margin(gs));
      const bool spread = gs.n >= 2 && ns.n >= 2 && (gs.std > 0 || ns.std > 0);
      const stats::Equivalence e = spread
                                       ? stats::tost(ns, gs, margin, kAlpha)
                                       : stats::Equivalence{ns.mean - gs.mean, ns.mean - gs.mean,
                                                            std::fabs(ns.mean - gs.mean) <= margin};
      if (!e.equivalent)
        fail(k, g.first_job, metric,
             fmt::format("golden {}, now {}: difference in [{:.3g}, {:.3g}], margin ±{:.3g}",
                         summary_text(gs), summary_text(ns), e.low, e.high, margin));
    }
  }
  *equivalent = failed == 0;
  std::string out;
  if (!rows.empty())
    out += fmt::format("{:>5}  {:<16}  {:<26}  {}\n", "point", "first member", "metric",
                       "golden and now: mean ± std (members)") +
           rows;
  out += fmt::format(
      "repro --statistical: {} — {} of {} metrics of {} design points {} (90% Welch interval of "
      "the difference of the means within ±margin: two one-sided tests at alpha = 0.05; "
      "default margin {} standard deviations of the golden members)\n",
      failed ? "NOT EQUIVALENT" : "EQUIVALENT", failed ? failed : tests, tests, golden.size(),
      failed ? "outside their margin" : "within their margin", kDefaultMarginStds);
  return out;
}

}  // namespace cyclo
