// cyclo compare --db A.db --study S --by KEY | --a K=V,... --b K=V,... | --db A.db --study S
// --db B.db [--study T]: which metric differences between design points are real (MODEL.md
// §10). Within one study, each pair of adjacent values of KEY with the other swept keys
// equal, or the design points named by each --a and the --b beside it (models that differ
// in several keys at once); between two studies (two databases, builds, compilers), the
// same design point in both. Each metric (or those of --metrics) by Welch's
// t test of the members' means, Holm's correction over every test of the call (the
// family-wise false-alarm rate is alpha = 0.05); a metric without spread in both groups
// (a count, a flag, a bound) by equality.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <map>

#include "db/results.h"
#include "db/sqlite.h"
#include "db/statistics.h"
#include "runner/commands.h"
#include "runner/ensemble.h"
#include "runner/errors.h"
#include "runner/job.h"

namespace cyclo {

namespace {

constexpr double kAlpha = 0.05;

struct CompareArgs {
  std::vector<std::string> dbs;
  std::vector<std::string> studies;
  std::string by;
  std::vector<std::string> a, b;  // design points, "key=value,key=value"
  std::vector<std::string> metrics;
  bool all = false;
};

struct Pair {
  std::string what;  // the design points compared
  const DesignPoint* a;
  const DesignPoint* b;
};

struct Test {
  size_t pair;
  std::string metric;
  stats::Summary a, b;
  enum Kind { welch, equality } kind;
  double p = 1;            // welch
  bool different = false;  // after Holm (welch) or by equality
};

std::string trim(std::string_view s) {
  const size_t first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return "";
  return std::string(s.substr(first, s.find_last_not_of(" \t") - first + 1));
}

// "a, b, c", or `empty` for no names.
std::string listed(const std::vector<std::string>& names, const char* empty = "none") {
  return names.empty() ? empty : fmt::format("{}", fmt::join(names, ", "));
}

EnsembleTable read(const std::string& path, const std::string& study) {
  try {
    ResultsDb db(path, Access::read_only, engine_definitions());
    if (!db.study(study)) {
      const auto names = db.study_names();
      throw InputError(fmt::format("{}: no study '{}' (studies: {})", path, study,
                                   listed(names)));
    }
    return read_ensembles(db, study);
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
}

// Adjacent values of `by`, the other keys equal.
std::vector<Pair> pairs_by(const EnsembleTable& t, const std::string& by, const std::string& db) {
  const auto it = std::find(t.keys.begin(), t.keys.end(), by);
  if (it == t.keys.end())
    throw InputError(fmt::format(
        "{}: study '{}' does not sweep {} (its design points differ "
        "in: {})",
        db, t.study, by, listed(t.keys, "nothing")));
  const size_t k = static_cast<size_t>(it - t.keys.begin());
  std::map<std::vector<std::string>, std::vector<const DesignPoint*>> groups;
  std::vector<std::vector<std::string>> order;
  for (const auto& p : t.points) {
    std::vector<std::string> rest;
    for (size_t i = 0; i < t.keys.size(); ++i)
      if (i != k) rest.push_back(p.values[i].text);
    if (!groups.count(rest)) order.push_back(rest);
    groups[rest].push_back(&p);
  }
  std::vector<Pair> out;
  for (const auto& rest : order) {
    auto& g = groups[rest];
    std::stable_sort(g.begin(), g.end(), [&](const DesignPoint* x, const DesignPoint* y) {
      return x->values[k] < y->values[k];
    });
    std::string others;
    for (size_t i = 0, r = 0; i < t.keys.size(); ++i)
      if (i != k) others += fmt::format(", {}={}", t.keys[i], rest[r++]);
    for (size_t i = 0; i + 1 < g.size(); ++i)
      out.push_back(
          {fmt::format("{} {} vs {}{}", by, g[i]->values[k].text, g[i + 1]->values[k].text, others),
           g[i], g[i + 1]});
  }
  return out;
}

// The one design point whose swept values include those of `filter` ("key=value,..."; a
// number as it is typed, an enum by its name). `option` names it in messages.
const DesignPoint& pick(const EnsembleTable& t, const std::string& option,
                        const std::string& filter) {
  const std::string where = fmt::format("{} '{}'", option, filter);
  std::vector<std::pair<size_t, std::string>> terms;
  for (std::string_view rest = filter; !rest.empty();) {
    const size_t comma = rest.find(',');
    const std::string term = trim(rest.substr(0, comma));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    const size_t eq = term.find('=');
    if (eq == std::string::npos || trim(term.substr(0, eq)).empty() || trim(term.substr(eq + 1)).empty())
      throw InputError(fmt::format("{}: expected key=value[,key=value...], got '{}'", where, term));
    const std::string key = trim(term.substr(0, eq));
    const auto it = std::find(t.keys.begin(), t.keys.end(), key);
    if (it == t.keys.end())
      throw InputError(fmt::format("{}: study '{}' does not sweep {} (its design points differ in: {})",
                                   where, t.study, key, listed(t.keys, "nothing")));
    terms.emplace_back(static_cast<size_t>(it - t.keys.begin()), trim(term.substr(eq + 1)));
  }
  if (terms.empty()) throw InputError(fmt::format("{}: expected key=value[,key=value...]", where));
  auto holds = [](const PointValue& v, const std::string& want) {
    if (v.text == want) return true;
    double x = 0;
    const auto [end, ec] = std::from_chars(want.data(), want.data() + want.size(), x);
    return v.number && ec == std::errc() && end == want.data() + want.size() && x == v.x;
  };
  std::vector<const DesignPoint*> found;
  for (const auto& p : t.points)
    if (std::all_of(terms.begin(), terms.end(),
                    [&](const auto& term) { return holds(p.values[term.first], term.second); }))
      found.push_back(&p);
  if (found.empty())
    throw InputError(fmt::format("{}: no design point of study '{}' has these values", where, t.study));
  if (found.size() > 1) {
    std::vector<std::string> differ;
    for (size_t k = 0; k < t.keys.size(); ++k)
      if (std::any_of(found.begin(), found.end(),
                      [&](const DesignPoint* p) { return !(p->values[k] == found[0]->values[k]); }))
        differ.push_back(t.keys[k]);
    throw InputError(fmt::format("{}: {} design points of study '{}' have these values (they "
                                 "differ in {}): name one",
                                 where, found.size(), t.study, listed(differ)));
  }
  return *found[0];
}

// Each --a against the --b beside it.
std::vector<Pair> pairs_named(const EnsembleTable& t, const CompareArgs& a) {
  if (a.a.size() != a.b.size())
    throw InputError(fmt::format("give each --a with its --b (got {} --a and {} --b)", a.a.size(),
                                 a.b.size()));
  std::vector<Pair> out;
  for (size_t i = 0; i < a.a.size(); ++i)
    out.push_back({fmt::format("{} vs {}", a.a[i], a.b[i]), &pick(t, "--a", a.a[i]),
                   &pick(t, "--b", a.b[i])});
  return out;
}

// The same design points in both.
std::vector<Pair> pairs_between(const EnsembleTable& a, const EnsembleTable& b) {
  if (a.keys != b.keys)
    throw InputError(fmt::format(
        "studies '{}' and '{}' have other design points (swept keys {} against {}): compare "
        "studies of the same sweep",
        a.study, b.study, listed(a.keys), listed(b.keys)));
  std::vector<Pair> out;
  for (const auto& p : a.points)
    for (const auto& q : b.points)
      if (p.values == q.values) out.push_back({describe_point(a, p), &p, &q});
  return out;
}

std::string mean_text(const stats::Summary& s) {
  return s.n >= 2 ? fmt::format("{:.6g} ± {:.2g}", s.mean, s.ci95) : fmt::format("{:.6g}", s.mean);
}

int run_compare(const CompareArgs& a) {
  if (a.dbs.size() > 2 || a.studies.size() > 2 || a.studies.size() < 1)
    throw InputError(
        "give --db A.db --study S --by KEY, or two studies: --db A.db --study S "
        "[--db B.db] [--study T]");
  const bool two = a.dbs.size() == 2 || a.studies.size() == 2;
  const bool named = !a.a.empty() || !a.b.empty();
  if (two && (!a.by.empty() || named))
    throw InputError(fmt::format(
        "{} compares design points within one study; between two studies the "
        "same design points are compared (leave it out)",
        a.by.empty() ? "--a/--b" : "--by"));
  if (named && !a.by.empty())
    throw InputError("give --by KEY or pairs of --a and --b, not both");
  if (!two && !named && a.by.empty())
    throw InputError(
        "give --by KEY (compare adjacent values of KEY within the study), --a K=V,... --b "
        "K=V,... (two design points), or a second --db or --study");
  const EnsembleTable first = read(a.dbs[0], a.studies[0]);
  EnsembleTable second;
  std::vector<Pair> pairs;
  if (two) {
    second = read(a.dbs.back(), a.studies.back());
    pairs = pairs_between(first, second);
  } else if (named) {
    pairs = pairs_named(first, a);
  } else {
    pairs = pairs_by(first, a.by, a.dbs[0]);
  }
  if (pairs.empty())
    throw InputError(two ? "the two studies have no design point in common"
                         : fmt::format("no two design points differ only in {}", a.by));
  for (const auto& m : a.metrics)
    if (std::find(first.metrics.begin(), first.metrics.end(), m) == first.metrics.end())
      throw InputError(fmt::format("--metrics: no metric {} in study '{}' (metrics: {})", m,
                                   first.study, listed(first.metrics)));
  const std::vector<std::string>& metrics = a.metrics.empty() ? first.metrics : a.metrics;

  std::vector<Test> tests;
  long long untested = 0;
  for (size_t i = 0; i < pairs.size(); ++i)
    for (const auto& m : metrics) {
      auto x = pairs[i].a->metrics.find(m);
      auto y = pairs[i].b->metrics.find(m);
      if (x == pairs[i].a->metrics.end() || y == pairs[i].b->metrics.end()) {
        ++untested;
        continue;
      }
      Test t{i, m, stats::summarize(x->second), stats::summarize(y->second), Test::welch};
      const bool flat = t.a.min == t.a.max && t.b.min == t.b.max;
      if (flat) {
        t.kind = Test::equality;
        t.different = t.a.mean != t.b.mean;
      } else if (t.a.n < 2 || t.b.n < 2) {
        ++untested;
        continue;
      } else {
        t.p = stats::welch(t.a, t.b).p;
      }
      tests.push_back(t);
    }
  std::vector<double> p;
  for (const auto& t : tests)
    if (t.kind == Test::welch) p.push_back(t.p);
  const std::vector<bool> significant = stats::holm(p, kAlpha);
  for (size_t i = 0, w = 0; i < tests.size(); ++i)
    if (tests[i].kind == Test::welch) tests[i].different = significant[w++];

  const std::string name_a = fmt::format("{}:{}", a.dbs[0], a.studies[0]);
  const std::string name_b =
      two ? fmt::format("{}:{}", a.dbs.back(), a.studies.back()) : std::string("B");
  size_t width = 4;
  for (const auto& pair : pairs) width = std::max(width, pair.what.size());
  std::string out =
      fmt::format("{:<{}}  {:<26}  {:>24}  {:>24}  {:>12}  {:>9}  {}\n", "pair", width, "metric",
                  two ? "mean A (±ci95)" : named ? "mean --a (±ci95)" : "mean (±ci95)",
                  two ? "mean B (±ci95)" : named ? "mean --b (±ci95)" : "mean, next value",
                  "difference", "p", "verdict");
  long long different = 0, equalities = 0;
  for (const auto& t : tests) {
    different += t.different;
    equalities += t.kind == Test::equality;
    if (!t.different && !a.all) continue;
    out += fmt::format("{:<{}}  {:<26}  {:>24}  {:>24}  {:>12.4g}  {:>9}  {}\n", pairs[t.pair].what,
                       width, t.metric, mean_text(t.a), mean_text(t.b), t.b.mean - t.a.mean,
                       t.kind == Test::welch ? fmt::format("{:.2g}", t.p) : "=",
                       t.different ? (t.kind == Test::welch ? "significant" : "differs")
                                   : (t.kind == Test::welch ? "-" : "equal"));
  }
  fmt::print("{}", out);
  if (two) fmt::print("A = {}, B = {}\n", name_a, name_b);
  fmt::print(
      "{}: {} of {} metric differences over {} pair{} significant at 95% (Welch's t test, "
      "Holm's correction over the {} t tests; {} without spread compared for "
      "equality){}\n",
      different ? "DIFFERENT" : "NO SIGNIFICANT DIFFERENCE", different, tests.size(), pairs.size(),
      pairs.size() == 1 ? "" : "s", p.size(), equalities,
      untested ? fmt::format("; {} untested (fewer than 2 members with a value)", untested) : "");
  return kExitOk;
}

}  // namespace

void setup_compare(CLI::App& sub, Action& action) {
  auto a = std::make_shared<CompareArgs>();
  sub.add_option("--db", a->dbs, "Results database (twice: a second one, for --study T)")
      ->required()
      ->check(database_name());
  sub.add_option("--study", a->studies, "Study (twice: the second database's, or a second one)")
      ->required();
  sub.add_option("--by", a->by, "Compare adjacent values of this swept key, the others equal")
      ->type_name("KEY");
  sub.add_option("--a", a->a, "A design point by swept values, against the --b beside it")
      ->type_name("KEY=VALUE,...")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  sub.add_option("--b", a->b, "The design point the --a beside it is compared with")
      ->type_name("KEY=VALUE,...")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  sub.add_option("--metrics", a->metrics, "Test only these metrics (comma-separated)")
      ->type_name("NAME,...")
      ->delimiter(',');
  sub.add_flag("--all", a->all, "List every test, not only the differences");
  sub.footer(
      "The members of a design point are its jobs of every solver.perturbation (a study's\n"
      "ensemble: {members: M}). Each metric's means are compared by Welch's t test with Holm's\n"
      "correction over all tests of the call: the chance of any false alarm is at most 5%.\n"
      "Metrics without spread in both groups (counts, flags) are compared for equality.\n"
      "--a and --b (repeated: pairs in order) name design points that may differ in several\n"
      "keys, e.g. --a 'profile.discretization=arc_length,contact.damping=300'.");
  sub.callback([&action, a] { action = [a] { return run_compare(*a); }; });
}

}  // namespace cyclo
