#include "runner/study.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <bit>
#include <utility>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <functional>
#include <limits>
#include <map>

#include "engine/detmath.h"
#include "engine/metrics.h"
#include "db/json.h"
#include "engine/sha256.h"
#include "engine/simulate.h"
#include "runner/errors.h"
#include "runner/splitmix.h"
#include "runner/text.h"
#include "runner/yaml_load.h"

namespace cyclo {

namespace {

// The smallest batch next(n, out) makes on two threads; next(Job&) makes batches of it.
constexpr size_t kAhead = 1024;

Origin at(const YAML::Node& n, const std::string& file) { return origin_of(n, file); }

// Sizes of sweeps that may not fit a long long saturate, so that --max-jobs refuses them.
constexpr long long kTooMany = std::numeric_limits<long long>::max();
long long saturating_add(long long a, long long b) { return a > kTooMany - b ? kTooMany : a + b; }
long long saturating_mul(long long a, long long b) {
  return a != 0 && b > kTooMany / a ? kTooMany : a * b;
}

// Collects a study's problems and throws them together.
class Problems {
 public:
  void add(const Origin& o, std::string msg) { list_.push_back(o.prefix() + msg); }
  bool empty() const { return list_.empty(); }
  void throw_if_any() const {
    if (list_.empty()) return;
    std::string all;
    for (const auto& p : list_) {
      if (!all.empty()) all += '\n';
      all += p;
    }
    throw InputError(all);
  }

 private:
  std::vector<std::string> list_;
};

// A pseudo-random permutation of [0, n) evaluated one index at a time (a Feistel network
// with cycle-walking), so a Latin hypercube of any size needs no stored permutation.
uint64_t permute(uint64_t i, uint64_t n, uint64_t key) {
  int half = 1;
  while (half < 32 && (uint64_t{1} << (2 * half)) < n) ++half;
  const uint64_t mask = (uint64_t{1} << half) - 1;
  do {
    uint64_t l = i >> half, r = i & mask;
    for (int round = 0; round < 4; ++round) {
      uint64_t f = splitmix64(r ^ splitmix64(key + static_cast<uint64_t>(round))) & mask;
      uint64_t t = l ^ f;
      l = r;
      r = t;
    }
    i = (l << half) | r;
  } while (i >= n);
  return i;
}

double unit_random(uint64_t seed, uint64_t var, uint64_t i) {
  const uint64_t bits = splitmix64(splitmix64(seed ^ splitmix64(var)) ^ i);
  return static_cast<double>(bits >> 11) * 0x1.0p-53;  // [0, 1)
}

// log-space interpolation with cyclo's own exp/log (MODEL.md §9).
double log_lerp(double a, double b, double u) {
  return dm::exp(dm::log(a) + u * (dm::log(b) - dm::log(a)));
}

// A tolerance block's deviation of variable v (at sleeve k, 0 for a single value) in its
// job j, within +-t: uniform, or normal with sigma t/3 cut at 3 sigma (Box-Muller with
// cyclo's own log and cos, drawing again beyond the cut). Its own stream per (v, k, j).
double deviation(uint64_t seed, uint64_t v, uint64_t k, uint64_t j, bool normal, double t) {
  const uint64_t stream = splitmix64(splitmix64(seed ^ splitmix64(v)) ^ splitmix64(~k)) ^ j;
  auto u = [&](uint64_t n) {  // [0, 1)
    return static_cast<double>(splitmix64(splitmix64(stream) + n) >> 11) * 0x1.0p-53;
  };
  if (!normal) return t * (2.0 * u(0) - 1.0);
  for (uint64_t n = 0;; n += 2) {
    const double z = std::sqrt(-2.0 * dm::log(1.0 - u(n))) * dm::cos(2.0 * dm::pi * u(n + 1));
    if (std::abs(z) <= 3.0) return t / 3.0 * z;
  }
}

// A key a tolerance block can vary: a number or a per-sleeve list.
bool is_tolerance_key(int k) {
  bool ok = false;
  int i = 0;
  Case c;
  for_each_key(c, [&](std::string_view, auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ == k) ok = std::is_same_v<T, double> || std::is_same_v<T, PerSleeve>;
  });
  return ok;
}

// Key k of c plus its deviations: one for a number, one per sleeve for a per-sleeve list.
void add_deviations(Case& c, int k, const std::function<double(int sleeve)>& d) {
  int i = 0;
  const int sleeves = c.gearbox.sleeves;
  for_each_key(c, [&](std::string_view, auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ != k) return;
    if constexpr (std::is_same_v<T, double>) {
      m += d(0);
    } else if constexpr (std::is_same_v<T, PerSleeve>) {
      std::vector<double> v(static_cast<size_t>(sleeves));
      for (int s = 0; s < sleeves; ++s) v[static_cast<size_t>(s)] = m.at(s) + d(s);
      m.values = std::move(v);
    }
  });
}

}  // namespace

double typed_decimal(double x) {
  // x rounded to `digits` significant digits, when that lies within 1e-12 relative of x.
  auto near = [x](int digits) -> std::optional<double> {
    char buf[40];
    const auto end = fmt::format_to_n(buf, sizeof buf, "{:.{}e}", x, digits - 1).out;
    double y = 0;
    if (std::from_chars(buf, end, y).ec != std::errc() || !(std::fabs(y - x) <= 1e-12 * std::fabs(x)))
      return std::nullopt;
    return y;
  };
  // The nearest 8-digit decimal is at least as close as any shorter one (which is an 8-digit
  // decimal too): when it is not near, none is, and a value such as 1/3 costs one format.
  if (!std::isfinite(x) || x == 0 || !near(8)) return x;
  for (int digits = 1;; ++digits)
    if (const auto y = near(digits)) return *y;
}

namespace {

class StudyParser {
 public:
  StudyParser(Study& s, Problems& p, long long max_jobs) : s_(s), p_(p), max_jobs_(max_jobs) {}

  // Values written together (one list entry, or a single value): converted, and checked
  // for the bounds of their own keys; combinations with other keys are checked per job.
  std::vector<Assignment> values_together(const YAML::Node& map_or_value, int single_key = -1,
                                          const std::string& single_name = "") {
    CaseBuilder b(s_.base);
    std::vector<std::pair<int, Origin>> keys;
    auto add = [&](int k, const std::string& name, const YAML::Node& v) {
      const Origin o = at(v, s_.path);
      b.set(name, v, o);
      keys.emplace_back(k, o);
    };
    if (single_key >= 0) {
      add(single_key, single_name, map_or_value);
    } else {
      for (const auto& item : map_or_value) {
        std::string name;
        const int k = key(item.first, name);
        if (k >= 0) add(k, name, item.second);
      }
    }
    bool ok = b.problems().empty();
    for (const auto& m : b.problems()) p_.add({}, m);  // unknown keys, wrong types
    if (ok)
      for (const auto& [k, o] : keys)
        if (!holds_sweep_value(b.value(), k)) {
          p_.add(o, fmt::format("{}: a sweep value of this key is one number (a constant, or "
                                "one value for every sleeve); a time profile or a list of "
                                "sleeve values is set in the case file, under set: or with "
                                "--set, or drawn by a tolerance block",
                                case_keys()[static_cast<size_t>(k)]));
          ok = false;
        }
    if (ok)
      for (const auto& prob : validate(b.value()))
        for (const auto& [k, o] : keys)
          if (k == key_index(prob.key)) p_.add(o, fmt::format("{}: {}", prob.key, prob.message)), ok = false;
    std::vector<Assignment> out;
    if (ok)
      for (const auto& [k, o] : keys) out.push_back(Assignment{k, key_value(b.value(), k), o});
    return out;
  }

  std::optional<Assignment> value(int key, const std::string& name, const YAML::Node& v) {
    auto list = values_together(v, key, name);
    if (list.empty()) return std::nullopt;
    return list[0];
  }

  std::optional<Assignment> number(int key, const std::string& name, double x,
                                   const Origin& o) {
    Case c = s_.base;
    std::string expected = assign_number(c, key, x);
    if (!expected.empty()) {
      p_.add(o, fmt::format("{}: expected {}", name, expected));
      return std::nullopt;
    }
    for (const auto& prob : validate(c))
      if (prob.key == name) {
        p_.add(o, fmt::format("{}: {}", name, prob.message));
        return std::nullopt;
      }
    return Assignment{key, key_value(c, key), o};
  }

  // The index of a swept key (its name in `name`), or -1 after reporting it.
  int key(const YAML::Node& k, std::string& name) {
    const std::optional<std::string> text = read_string(k);
    if (!text) {
      p_.add(at(k, s_.path), fmt::format("expected a case key, got {}", describe(k)));
      return -1;
    }
    name = *text;
    const int idx = key_index(name);
    if (idx < 0 && is_case_section(name)) {
      p_.add(at(k, s_.path), fmt::format("{} is a section; sweep its keys by their dotted "
                                         "names ({}.KEY)", name, name));
      return -1;
    }
    if (idx < 0) {
      const std::string hint = suggest_key(name);
      p_.add(at(k, s_.path), fmt::format("unknown key {} in the sweep{}", name,
                                         hint.empty() ? "" : " — did you mean " + hint + "?"));
      return -1;
    }
    if (is_output_key(name)) {
      p_.add(at(k, s_.path), fmt::format("{} is an output setting; it cannot be swept", name));
      return -1;
    }
    if (std::find(s_.swept.begin(), s_.swept.end(), idx) == s_.swept.end())
      s_.swept.push_back(idx);
    return idx;
  }

  // VALUES: a list, a single value, or a generator.
  std::vector<Assignment> values(int k, const std::string& name, const YAML::Node& v) {
    std::vector<Assignment> out;
    auto push = [&](std::optional<Assignment> a) {
      if (a) out.push_back(std::move(*a));
    };
    if (v.IsSequence()) {
      for (const auto& item : v) push(value(k, name, item));
    } else if (v.IsMap() && v.size() == 1 &&
               (v["linspace"] || v["logspace"] || v["range"])) {
      generator(k, name, v, push);
    } else if (v.IsMap() && name != "metrics.window") {
      p_.add(at(v, s_.path),
             fmt::format("{}: expected a list of values or one of linspace: [a, b, n], "
                         "logspace: [a, b, n], range: [start, stop, step]", name));
    } else {
      push(value(k, name, v));
    }
    if (out.empty() && p_.empty())
      p_.add(at(v, s_.path), fmt::format("{}: the sweep gives no values", name));
    return out;
  }

  template <class Push>
  void generator(int k, const std::string& name, const YAML::Node& v, Push& push) {
    const std::string kind = v.begin()->first.Scalar();  // values() matched it
    const YAML::Node args = v.begin()->second;
    const Origin o = at(args, s_.path);
    double a = 0, b = 0, c = 0;
    if (!args.IsSequence() || args.size() != 3 || !read_number(args[0], a) ||
        !read_number(args[1], b) || !read_number(args[2], c)) {
      std::string expected = "three numbers";  // said with a double's range where one is beyond it
      if (args.IsSequence())
        for (const auto& arg : args)
          if (out_of_range_number(arg)) expected = number_expected(arg, "three numbers");
      p_.add(o, fmt::format("{}: {} expects {}", name, kind, expected));
      return;
    }
    if (!is_numeric_key(k)) {
      p_.add(o, fmt::format("{}: {} needs a numeric key", name, kind));
      return;
    }
    if (kind == "range") {
      if (!(c != 0) || !std::isfinite(a + b + c) || (b - a) / c > kMaxValues) {
        p_.add(o, fmt::format("{}: range: [start, stop, step] needs a finite step that "
                              "reaches stop", name));
        return;
      }
      if (!fits(std::ceil((b - a) / c), o, name, "range")) return;
      for (long long i = 0;; ++i) {
        const double x = typed_decimal(a + static_cast<double>(i) * c);
        if (c > 0 ? x >= b : x <= b) break;
        push(number(k, name, x, o));
      }
      return;
    }
    if (!(c >= 1) || c != std::floor(c) || c > kMaxValues) {
      p_.add(o, fmt::format("{}: {}: [a, b, n] needs a whole number n >= 1", name, kind));
      return;
    }
    if (!fits(c, o, name, kind)) return;
    const long long n = static_cast<long long>(c);
    if (kind == "logspace" && !(a > 0 && b > 0)) {
      p_.add(o, fmt::format("{}: logspace needs positive bounds", name));
      return;
    }
    for (long long i = 0; i < n; ++i) {
      const double u = n == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(n - 1);
      double x = typed_decimal(kind == "linspace" ? a + (b - a) * u : log_lerp(a, b, u));
      if (i == n - 1 && n > 1) x = b;  // the end is exact
      if (i == 0) x = a;
      push(number(k, name, x, o));
    }
  }

  // Values are held per generator (a case each), so one that alone gives more values than
  // the study may have jobs is refused before they are made.
  bool fits(double count, const Origin& o, const std::string& name, const std::string& kind) {
    if (count <= static_cast<double>(max_jobs_)) return true;
    p_.add(o, fmt::format("{}: {} gives {} values, more than --max-jobs {}", name, kind,
                          static_cast<long long>(count), max_jobs_));
    return false;
  }

  void block(const YAML::Node& node) {
    const Origin o = at(node, s_.path);
    const std::optional<std::string> name =
        node.IsMap() && node.size() == 1 ? read_string(node.begin()->first) : std::nullopt;
    if (!name) {
      p_.add(o, "a sweep block is a map with one of grid, zip, list, centered, random, "
                "tolerance, boundary");
      return;
    }
    const std::string kind = *name;
    const YAML::Node body = node.begin()->second;
    SweepBlock b{};
    b.origin = o;
    if (kind == "grid" || kind == "zip") {
      b.kind = kind == "grid" ? SweepBlock::Kind::grid : SweepBlock::Kind::zip;
      if (!body.IsMap() || body.size() == 0) {
        p_.add(at(body, s_.path), fmt::format("{}: expected a map KEY: VALUES", kind));
        return;
      }
      for (const auto& item : body) {
        std::string name;
        const int k = key(item.first, name);
        if (k >= 0) b.axes.push_back(values(k, name, item.second));
      }
      if (b.kind == SweepBlock::Kind::zip)
        for (const auto& axis : b.axes)
          if (axis.size() != b.axes[0].size()) {
            p_.add(at(body, s_.path),
                   fmt::format("zip: the lists have unequal lengths ({} and {})",
                               b.axes[0].size(), axis.size()));
            return;
          }
    } else if (kind == "list") {
      b.kind = SweepBlock::Kind::list;
      if (!body.IsSequence()) {
        p_.add(at(body, s_.path), "list: expected a list of maps {KEY: VALUE, ...}");
        return;
      }
      for (const auto& entry : body) {
        if (!entry.IsMap()) {
          p_.add(at(entry, s_.path), "list: each entry is a map {KEY: VALUE, ...}");
          continue;
        }
        b.entries.push_back(values_together(entry));
      }
    } else if (kind == "centered") {
      b.kind = SweepBlock::Kind::centered;
      centered(body, b);
    } else if (kind == "random") {
      b.kind = SweepBlock::Kind::random;
      random(body, b);
    } else if (kind == "tolerance") {
      b.kind = SweepBlock::Kind::tolerance;
      tolerance(body, b);
    } else if (kind == "boundary") {
      boundary(body, o);
      return;
    } else {
      p_.add(at(node.begin()->first, s_.path),
             fmt::format("unknown sweep block {} (expected grid, zip, list, centered, random, "
                         "tolerance or boundary)", kind));
      return;
    }
    s_.blocks.push_back(std::move(b));
  }

  void centered(const YAML::Node& body, SweepBlock& b) {
    if (!body.IsMap() || !body["center"] || !body["steps"] || !body["center"].IsMap() ||
        !body["steps"].IsMap()) {
      p_.add(at(body, s_.path), "centered: expected {center: {KEY: X}, steps: {KEY: [step, count]}}");
      return;
    }
    const std::vector<Assignment> center = values_together(body["center"]);
    b.entries.push_back(center);
    for (const auto& item : body["steps"]) {
      std::string name;
      const int k = key(item.first, name);
      if (k < 0) continue;
      auto c = std::find_if(center.begin(), center.end(), [&](auto& a) { return a.key == k; });
      const YAML::Node steps = item.second;
      const Origin o = at(steps, s_.path);
      double step = 0, count = 0;
      if (!steps.IsSequence() || steps.size() != 2 || !read_number(steps[0], step) ||
          !read_number(steps[1], count) || !std::isfinite(step) || !(count >= 1) ||
          count != std::floor(count)) {
        p_.add(o, fmt::format("{}: steps are [step, count] with a whole count >= 1", name));
        continue;
      }
      // Each step is two jobs, held as cases.
      const long long jobs = static_cast<long long>(b.entries.size());
      if (count > static_cast<double>((max_jobs_ - jobs) / 2)) {
        p_.add(o, fmt::format("{}: a count of {} gives more than --max-jobs {} jobs", name,
                              count, max_jobs_));
        continue;
      }
      if (c == center.end() || !is_numeric_key(k)) {
        p_.add(o, fmt::format("{}: a stepped key needs a numeric value in center", name));
        continue;
      }
      Case centre = s_.base;
      set_key(centre, k, c->value);
      const std::optional<double> x0 = key_number(centre, k);
      if (!x0) {
        p_.add(c->origin, fmt::format("{}: the centre of a stepped key must be a number, not null",
                                      name));
        continue;
      }
      for (int sign : {+1, -1})
        for (long long j = 1; j <= static_cast<long long>(count); ++j) {
          auto a = number(k, name, typed_decimal(*x0 + static_cast<double>(sign * j) * step), o);
          if (!a) continue;
          std::vector<Assignment> e = center;
          for (auto& x : e)
            if (x.key == k) x = *a;
          b.entries.push_back(std::move(e));
        }
    }
  }

  // tolerance: {samples: N, seed: S, distribution: uniform | normal, vary: {KEY: T}}: a
  // tolerance Monte Carlo, each KEY its base value plus a deviation within +-T.
  void tolerance(const YAML::Node& body, SweepBlock& b) {
    const Origin o = at(body, s_.path);
    constexpr const char* kForm =
        "tolerance: expected {samples: N, seed: S, distribution: uniform | normal, vary: {KEY: "
        "T}}";
    if (!body.IsMap() || !body["samples"] || !body["vary"] || !body["vary"].IsMap()) {
      p_.add(o, kForm);
      return;
    }
    for (const auto& item : body) {
      const std::optional<std::string> k = read_string(item.first);
      if (!k || (*k != "samples" && *k != "seed" && *k != "distribution" && *k != "vary"))
        p_.add(at(item.first, s_.path),
               fmt::format("tolerance: unknown key {} (expected samples, seed, distribution, vary)",
                           k ? *k : describe(item.first)));
    }
    long long seed = 0;
    if (!read_integer(body["samples"], b.samples) ||
        (body["seed"] && (!read_integer(body["seed"], seed) || seed < 0))) {
      p_.add(o, "tolerance: samples and seed are whole numbers (seed >= 0)");
      return;
    }
    b.seed = static_cast<uint64_t>(seed);
    if (b.samples < 1) p_.add(at(body["samples"], s_.path), "tolerance: samples must be >= 1");
    bool normal = false;
    if (const YAML::Node d = body["distribution"]) {
      const std::optional<std::string> name = read_string(d);
      if (!name || (*name != "uniform" && *name != "normal"))
        p_.add(at(d, s_.path), fmt::format("tolerance: distribution is uniform or normal, got {}",
                                           describe(d)));
      normal = name && *name == "normal";
    }
    for (const auto& item : body["vary"]) {
      std::string name;
      const int k = key(item.first, name);
      if (k < 0) continue;
      const Origin vo = at(item.second, s_.path);
      double t = 0;
      if (!is_tolerance_key(k)) {
        p_.add(vo, fmt::format("{}: a tolerance applies to a number or a per-sleeve list", name));
        continue;
      }
      if (!read_number(item.second, t) || !(t > 0)) {
        p_.add(vo, fmt::format("{}: expected a tolerance T > 0 (deviations within +-T), got {}",
                               name, describe(item.second)));
        continue;
      }
      b.variables.push_back({k, normal, 0.0, t, vo});
    }
  }

  // boundary: {key: K, range: [a, b], scale: log | linear, criterion: C, tol: T, members: M}.
  void boundary(const YAML::Node& body, const Origin& o) {
    if (s_.boundary) {
      p_.add(o, fmt::format("boundary: a study has at most one boundary block (one is at {})",
                            s_.boundary->origin.place()));
      return;
    }
    const std::string expected =
        "boundary: expected {key: KEY, range: [a, b], scale: log | linear, criterion: METRIC | "
        "{metric: M, above: X} | {metric: M, below: X}, tol: T, members: 1}";
    if (!body.IsMap()) {
      p_.add(at(body, s_.path), expected);
      return;
    }
    static const std::vector<std::string> kKeys = {"key", "range", "scale", "criterion", "tol",
                                                   "members"};
    bool ok = true;
    for (const auto& item : body) {
      const std::optional<std::string> k = read_string(item.first);
      if (k && std::find(kKeys.begin(), kKeys.end(), *k) != kKeys.end()) continue;
      const std::string hint = k ? nearest_name(*k, kKeys) : "";
      p_.add(at(item.first, s_.path),
             fmt::format("boundary: unknown key {} (expected key, range, scale, criterion, tol or "
                         "members){}", k ? *k : describe(item.first),
                         hint.empty() ? "" : " — did you mean " + hint + "?"));
      ok = false;
    }
    for (const char* required : {"key", "range", "criterion", "tol"})
      if (!body[required]) {
        p_.add(o, fmt::format("boundary: missing key {}: ({})", required, expected));
        ok = false;
      }
    if (!ok) return;
    BoundarySpec b;
    b.origin = o;
    std::string name;
    b.key = key(body["key"], name);
    if (b.key < 0) return;
    Case probe = s_.base;
    if (!is_numeric_key(b.key) || !assign_number(probe, b.key, 0.5).empty()) {
      p_.add(at(body["key"], s_.path),
             fmt::format("boundary.key: {} is not a real number; bisection needs a key that "
                         "takes every value between the ends of the range", name));
      ok = false;
    }
    if (const YAML::Node scale = body["scale"]) {
      const std::optional<std::string> v = read_string(scale);
      if (v != "log" && v != "linear") {
        p_.add(at(scale, s_.path), fmt::format("boundary.scale: expected log or linear, got {}",
                                               describe(scale)));
        ok = false;
      }
      b.log = v == "log";
    }
    const YAML::Node range = body["range"];
    const Origin ro = at(range, s_.path);
    if (!range.IsSequence() || range.size() != 2 || !read_number(range[0], b.low) ||
        !read_number(range[1], b.high) || !std::isfinite(b.low) || !std::isfinite(b.high)) {
      p_.add(ro, fmt::format("boundary.range: expected [a, b], two numbers, got {}",
                             describe(range)));
      ok = false;
    } else if (b.low == b.high) {
      p_.add(ro, fmt::format("boundary.range: its ends are equal ({}); a bracket needs two "
                             "different values", b.low));
      ok = false;
    } else {
      if (b.low > b.high) std::swap(b.low, b.high);
      if (b.log && !(b.low > 0)) {
        p_.add(ro, "boundary.range: scale log needs positive ends");
        ok = false;
      } else if (ok && (!number(b.key, name, b.low, ro) || !number(b.key, name, b.high, ro))) {
        ok = false;  // an end that is not a valid value of the key, said by number()
      }
    }
    const YAML::Node tol = body["tol"];
    if (!read_number(tol, b.tol) || !(b.tol > 0) || !std::isfinite(b.tol)) {
      p_.add(at(tol, s_.path), fmt::format("boundary.tol: expected a number > 0 (the bracket's "
                                           "width at which to stop{}), got {}",
                                           b.log ? ", relative" : "", describe(tol)));
      ok = false;
    }
    if (!criterion(body["criterion"], b)) ok = false;
    if (const YAML::Node members = body["members"]) {
      long long n = 0;
      // Odd, so that the majority of the members always decides (no ties).
      if (!read_integer(members, n) || n < 1 || n % 2 == 0 || n > kMaxPerturbation + 1) {
        p_.add(at(members, s_.path),
               fmt::format("boundary.members: expected an odd whole number from 1 to {} (the "
                           "criterion holds when it holds for the majority of the members), "
                           "got {}",
                           kMaxPerturbation + 1, describe(members)));
        ok = false;
      } else {
        b.members = static_cast<int>(n);
      }
    }
    if (ok && b.bisections() > 60) {
      p_.add(at(tol, s_.path), fmt::format("boundary.tol: {} needs {} bisections of the range, "
                                           "more than 60", b.tol, b.bisections()));
      ok = false;
    }
    if (ok) s_.boundary = b;
  }

  // criterion: a 0/1 metric's name, or {metric: M, above: X} / {metric: M, below: X}.
  bool criterion(const YAML::Node& c, BoundarySpec& b) {
    const Origin o = at(c, s_.path);
    std::vector<std::string> metrics;
    for (const auto& d : metric_table()) metrics.emplace_back(d.name);
    auto known = [&](const YAML::Node& n, std::string& out) {
      const std::optional<std::string> name = read_string(n);
      if (name && std::find(metrics.begin(), metrics.end(), *name) != metrics.end()) {
        out = *name;
        return true;
      }
      const std::string hint = name ? nearest_name(*name, metrics) : "";
      p_.add(at(n, s_.path), fmt::format("boundary.criterion: unknown metric {}{}",
                                         name ? *name : describe(n),
                                         hint.empty() ? "" : " — did you mean " + hint + "?"));
      return false;
    };
    if (c.IsScalar()) {
      if (!known(c, b.metric)) return false;
      if (b.metric != "converged") {
        p_.add(o, fmt::format("boundary.criterion: {0} is not a 0/1 metric; write {{metric: {0}, "
                              "above: X}} or {{metric: {0}, below: X}}", b.metric));
        return false;
      }
      return true;
    }
    const bool above = c.IsMap() && c["above"], below = c.IsMap() && c["below"];
    if (!c.IsMap() || !c["metric"] || above == below || c.size() != 2) {
      p_.add(o, fmt::format("boundary.criterion: expected a 0/1 metric (converged), {{metric: M, "
                            "above: X}} or {{metric: M, below: X}}, got {}", describe(c)));
      return false;
    }
    if (!known(c["metric"], b.metric)) return false;
    const YAML::Node x = above ? c["above"] : c["below"];
    if (!read_number(x, b.threshold) || !std::isfinite(b.threshold)) {
      p_.add(at(x, s_.path), fmt::format("boundary.criterion: {}: expected a number, got {}",
                                         above ? "above" : "below", describe(x)));
      return false;
    }
    b.test = above ? BoundarySpec::Test::above : BoundarySpec::Test::below;
    return true;
  }

  void random(const YAML::Node& body, SweepBlock& b) {
    const Origin o = at(body, s_.path);
    if (!body.IsMap() || !body["samples"] || !body["vary"] || !body["vary"].IsMap()) {
      p_.add(o, "random: expected {samples: N, seed: S, vary: {KEY: {uniform: [a, b]}}}");
      return;
    }
    long long seed = 0;
    if (!read_integer(body["samples"], b.samples) ||
        (body["seed"] && (!read_integer(body["seed"], seed) || seed < 0))) {
      p_.add(o, "random: samples and seed are whole numbers (seed >= 0)");
      return;
    }
    b.seed = static_cast<uint64_t>(seed);
    if (b.samples < 1) p_.add(at(body["samples"], s_.path), "random: samples must be >= 1");
    for (const auto& item : body["vary"]) {
      std::string name;
      const int k = key(item.first, name);
      if (k < 0) continue;
      const YAML::Node d = item.second;
      const Origin vo = at(d, s_.path);
      const std::optional<std::string> dist =
          d.IsMap() && d.size() == 1 ? read_string(d.begin()->first) : std::nullopt;
      const YAML::Node bounds = dist ? d.begin()->second : YAML::Node();
      double lo = 0, hi = 0;
      const bool ok = dist && (*dist == "uniform" || *dist == "loguniform") &&
                      is_numeric_key(k) && bounds.IsSequence() && bounds.size() == 2 &&
                      read_number(bounds[0], lo) && read_number(bounds[1], hi) && lo < hi &&
                      (*dist == "uniform" || lo > 0);
      if (!ok) {
        p_.add(vo, fmt::format("{}: expected {{uniform: [a, b]}} or {{loguniform: [a, b]}} "
                               "with a < b (and a > 0 for loguniform) on a numeric key", name));
        continue;
      }
      // Both bounds must be valid values of the key.
      if (number(k, name, lo, vo) && number(k, name, hi, vo))
        b.variables.push_back({k, *dist == "loguniform", lo, hi, vo});
    }
  }

 private:
  static constexpr double kMaxValues = 1e7;  // per generator, whatever --max-jobs says
  Study& s_;
  Problems& p_;
  long long max_jobs_;
};

void apply(const std::vector<Assignment>& list, Case& c) {
  for (const auto& a : list) set_key(c, a.key, a.value);
}

// The assignments block b makes for its local job j (random blocks write into c directly).
void apply_block(const SweepBlock& b, long long j, Case& c) {
  switch (b.kind) {
    case SweepBlock::Kind::grid:
      // Mixed radix, the last key fastest (as nested loops in the written order).
      for (size_t a = b.axes.size(); a-- > 0;) {
        const long long n = static_cast<long long>(b.axes[a].size());
        const auto& v = b.axes[a][static_cast<size_t>(j % n)];
        set_key(c, v.key, v.value);
        j /= n;
      }
      break;
    case SweepBlock::Kind::zip:
      for (const auto& axis : b.axes) set_key(c, axis[j].key, axis[j].value);
      break;
    case SweepBlock::Kind::list:
    case SweepBlock::Kind::centered:
      apply(b.entries[static_cast<size_t>(j)], c);
      break;
    case SweepBlock::Kind::random:
      for (size_t v = 0; v < b.variables.size(); ++v) {
        const auto& var = b.variables[v];
        const uint64_t n = static_cast<uint64_t>(b.samples);
        const uint64_t stratum = permute(static_cast<uint64_t>(j), n, splitmix64(b.seed + v));
        const double u = (static_cast<double>(stratum) + unit_random(b.seed, v, j)) /
                         static_cast<double>(n);
        double x = var.log ? log_lerp(var.lo, var.hi, u) : var.lo + (var.hi - var.lo) * u;
        if (assign_number(c, var.key, x) != "") assign_number(c, var.key, std::round(x));
      }
      break;
    case SweepBlock::Kind::tolerance:
      for (size_t v = 0; v < b.variables.size(); ++v) {
        const auto& var = b.variables[v];
        add_deviations(c, var.key, [&](int sleeve) {
          return deviation(b.seed, v, static_cast<uint64_t>(sleeve), static_cast<uint64_t>(j),
                           var.log, var.hi);
        });
      }
      break;
  }
}

// Job j of block b: its design point j / M of the block, and in an ensemble the member
// first + j % M.
void apply_job(const Study& s, const SweepBlock& b, long long j, Case& c) {
  apply_block(b, j / s.members(), c);
  if (s.ensemble.members > 0)
    c.solver.perturbation = s.ensemble.first + static_cast<int>(j % s.members());
}

// Where block b wrote key k for its design point j (for messages about a job that fails
// validation).
Origin origin_in_block(const SweepBlock& b, long long j, int k) {
  auto find = [&](const std::vector<Assignment>& list) -> std::optional<Origin> {
    for (const auto& a : list)
      if (a.key == k) return a.origin;
    return std::nullopt;
  };
  switch (b.kind) {
    case SweepBlock::Kind::grid:
      for (size_t a = b.axes.size(); a-- > 0;) {
        const long long n = static_cast<long long>(b.axes[a].size());
        if (b.axes[a][0].key == k) return b.axes[a][static_cast<size_t>(j % n)].origin;
        j /= n;
      }
      break;
    case SweepBlock::Kind::zip:
      for (const auto& axis : b.axes)
        if (axis[0].key == k) return axis[j].origin;
      break;
    case SweepBlock::Kind::list:
    case SweepBlock::Kind::centered:
      if (auto o = find(b.entries[static_cast<size_t>(j)])) return *o;
      break;
    case SweepBlock::Kind::random:
    case SweepBlock::Kind::tolerance:
      for (const auto& v : b.variables)
        if (v.key == k) return v.origin;
      break;
  }
  return b.origin;
}

const std::set<std::string> kStudyKeys = {"study", "description", "case", "set",
                                          "sweep", "ensemble", "timeseries", "db"};

}  // namespace

double BoundarySpec::range_in_scale() const {
  return log ? dm::log(high) - dm::log(low) : high - low;
}

double BoundarySpec::tol_in_scale() const { return log ? dm::log(1.0 + tol) : tol; }

int BoundarySpec::bisections() const {
  int k = 0;
  for (double w = range_in_scale(); w > tol_in_scale() && k <= 64; w /= 2) ++k;
  return k;
}

namespace {

// The keys a block sweeps.
std::vector<int> block_keys(const SweepBlock& b) {
  std::vector<int> keys;
  for (const auto& axis : b.axes)
    if (!axis.empty()) keys.push_back(axis[0].key);
  for (const auto& entry : b.entries)
    for (const auto& a : entry) keys.push_back(a.key);
  for (const auto& v : b.variables) keys.push_back(v.key);
  return keys;
}

}  // namespace

long long SweepBlock::size() const {
  switch (kind) {
    case Kind::grid: {
      long long n = 1;
      for (const auto& a : axes) n = saturating_mul(n, static_cast<long long>(a.size()));
      return n;
    }
    case Kind::zip:
      return axes.empty() ? 0 : static_cast<long long>(axes[0].size());
    case Kind::list:
    case Kind::centered:
      return static_cast<long long>(entries.size());
    case Kind::random:
    case Kind::tolerance:
      return samples;
  }
  return 0;
}

long long Study::raw_size() const {
  long long n = 0;
  for (const auto& b : blocks) n = saturating_add(n, b.size());
  return saturating_mul(n, members());
}

std::vector<std::string> Study::swept_names() const {
  std::vector<std::string> names;
  for (int k : swept) names.push_back(case_keys()[static_cast<size_t>(k)]);
  return names;
}

std::string Study::sets_json() const { return json_array(sets); }

std::string Study::definition_sha256() const {
  Sha256 h;
  for (const std::string* part : {&yaml_text, &case_text}) {
    h.update(std::to_string(part->size()) + ":");
    h.update(*part);
  }
  h.update(sets_json());
  return h.hex();
}

namespace {

// YAML forbids a key twice in one map, but yaml-cpp keeps both: the study refuses them at
// every level but the root's set:, whose case keys CaseBuilder checks.
void refuse_duplicate_keys(const YAML::Node& n, const std::string& file, Problems& p,
                           bool root) {
  if (n.IsSequence())
    for (const auto& item : n) refuse_duplicate_keys(item, file, p, false);
  if (!n.IsMap()) return;
  std::map<std::string, Origin> seen;
  for (const auto& item : n) {
    if (const std::optional<std::string> k = read_string(item.first)) {
      if (auto [first, inserted] = seen.emplace(*k, at(item.first, file)); !inserted)
        p.add(at(item.first, file), duplicate_key(*k, first->second));
      if (root && *k == "set") continue;
    }
    refuse_duplicate_keys(item.second, file, p, false);
  }
}

// A channel's name without its sleeve and pin numbers ("force_ext_#", "fn_w#_i#").
std::string channel_shape(std::string_view name) {
  std::string shape;
  for (char ch : name)
    if (!std::isdigit(static_cast<unsigned char>(ch)) || shape.empty() || shape.back() != '#')
      shape += std::isdigit(static_cast<unsigned char>(ch)) ? '#' : ch;
  return shape;
}

// timeseries: {every: N, channels: [NAME, ...]}: the names are those the base case records
// (any sleeve or pin number of their kind when the study sweeps how many there are).
void read_timeseries(const YAML::Node& t, Study& s, Problems& p) {
  if (!t.IsMap()) {
    p.add(at(t, s.path), fmt::format("timeseries: expected {{every: STEPS, channels: [NAME, "
                                     "...]}}, got {}", describe(t)));
    return;
  }
  static const std::vector<std::string> kKeys = {"every", "channels"};
  for (const auto& item : t) {
    const std::optional<std::string> k = read_string(item.first);
    if (k && std::find(kKeys.begin(), kKeys.end(), *k) != kKeys.end()) continue;
    const std::string hint = k ? nearest_name(*k, kKeys) : "";
    p.add(at(item.first, s.path),
          fmt::format("timeseries: unknown key {} (expected every or channels){}",
                      k ? *k : describe(item.first),
                      hint.empty() ? "" : " — did you mean " + hint + "?"));
  }
  s.timeseries.every = 10;
  if (const YAML::Node every = t["every"]) {
    long long n = 0;
    if (!read_integer(every, n) || n < 1 || n > std::numeric_limits<int>::max())
      p.add(at(every, s.path), fmt::format("timeseries.every: expected a whole number of "
                                           "steps >= 1, got {}", describe(every)));
    else
      s.timeseries.every = static_cast<int>(n);
  }
  const YAML::Node channels = t["channels"];
  if (!channels) return;
  if (!channels.IsSequence() || channels.size() == 0) {
    p.add(at(channels, s.path),
          fmt::format("timeseries.channels: expected a list of channel names (leave it out to "
                      "store every channel), got {}", describe(channels)));
    return;
  }
  const std::vector<std::string> names = channel_names(s.base);
  const bool counts_swept = std::any_of(s.swept.begin(), s.swept.end(), [](int k) {
    return k == key_index("gearbox.sleeves") || k == key_index("gearbox.output.pins");
  });
  for (const auto& ch : channels) {
    const std::optional<std::string> name = read_string(ch);
    if (!name) {
      p.add(at(ch, s.path), fmt::format("timeseries.channels: expected a channel name, got {}",
                                        describe(ch)));
      continue;
    }
    const bool known =
        std::find(names.begin(), names.end(), *name) != names.end() ||
        (counts_swept && std::any_of(names.begin(), names.end(), [&](const std::string& n) {
           return channel_shape(n) == channel_shape(*name);
         }));
    if (known) {
      s.timeseries.channels.push_back(*name);
      continue;
    }
    const std::string hint = nearest_name(*name, names);
    p.add(at(ch, s.path), fmt::format("timeseries.channels: unknown channel {}{}", *name,
                                      hint.empty() ? "" : " — did you mean " + hint + "?"));
  }
}

// ensemble: {members: M, first: K}: the members are solver.perturbation K..K+M-1 of every
// design point, appended to the swept keys (walked innermost).
void read_ensemble(const YAML::Node& e, Study& s, const CaseBuilder& base, Problems& p) {
  const std::string expected =
      "expected {members: M, first: K} (M >= 2 members, solver.perturbation K..K+M-1; K "
      "defaults to 0)";
  if (!e.IsMap()) {
    p.add(at(e, s.path), fmt::format("ensemble: {}, got {}", expected, describe(e)));
    return;
  }
  static const std::vector<std::string> kKeys = {"members", "first"};
  for (const auto& item : e) {
    const std::optional<std::string> k = read_string(item.first);
    if (k && std::find(kKeys.begin(), kKeys.end(), *k) != kKeys.end()) continue;
    const std::string hint = k ? nearest_name(*k, kKeys) : "";
    p.add(at(item.first, s.path),
          fmt::format("ensemble: unknown key {} (expected members or first){}",
                      k ? *k : describe(item.first),
                      hint.empty() ? "" : " — did you mean " + hint + "?"));
  }
  auto whole = [&](const char* key, long long lo, long long hi, long long fallback) {
    const YAML::Node n = e[key];
    if (!n) return fallback;
    long long v = 0;
    if (!read_integer(n, v) || v < lo || v > hi) {
      p.add(at(n, s.path), fmt::format("ensemble.{}: expected a whole number from {} to {}, "
                                       "got {}", key, lo, hi, describe(n)));
      return fallback;
    }
    return v;
  };
  if (!e["members"]) {
    p.add(at(e, s.path), "ensemble: missing key members: (" + expected + ")");
    return;
  }
  const long long first = whole("first", 0, kMaxPerturbation, 0);
  const long long members = whole("members", 2, kMaxPerturbation + 1, 0);
  if (members == 0) return;
  if (first + members - 1 > kMaxPerturbation) {
    p.add(at(e, s.path), fmt::format("ensemble: members {} from first {} reach "
                                     "solver.perturbation {}, above its bound {}",
                                     members, first, first + members - 1, kMaxPerturbation));
    return;
  }
  const int key = key_index("solver.perturbation");
  if (std::find(s.swept.begin(), s.swept.end(), key) != s.swept.end()) {
    p.add(at(e, s.path), "ensemble: the sweep also sweeps solver.perturbation; the members of "
                         "an ensemble are its values (drop one of the two)");
    return;
  }
  if (s.base.solver.perturbation != 0) {
    const Origin* o = base.origin("solver.perturbation");
    p.add(at(e, s.path), fmt::format("ensemble: solver.perturbation is also set to {}{}; the "
                                     "members of an ensemble are its values (drop the set)",
                                     s.base.solver.perturbation,
                                     o ? " at " + o->place() : ""));
    return;
  }
  s.ensemble = {static_cast<int>(members), static_cast<int>(first)};
  s.swept.push_back(key);
}

}  // namespace

Study load_study(const std::string& path, std::span<const std::string> sets, long long max_jobs) {
  return parse_study(read_file(path, "a study file (YAML)"), path, sets, max_jobs);
}

Study parse_study(std::string yaml_text, const std::string& path, std::span<const std::string> sets,
                  long long max_jobs) {
  Study s;
  s.path = path;
  s.yaml_text = std::move(yaml_text);
  s.sets.assign(sets.begin(), sets.end());
  YAML::Node root;
  try {
    root = load_yaml(s.yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(fmt::format("{}:{}:{}: {}", path, e.mark.line + 1, e.mark.column + 1,
                                 yaml_problem(e)));
  }
  Problems p;
  if (!root.IsMap()) throw InputError(path + ": a study file is a YAML map (study:, case:, sweep:)");
  for (const auto& item : root) {
    const std::optional<std::string> k = read_string(item.first);
    if (!k)
      p.add(at(item.first, path), fmt::format("expected a study key (study, description, case, "
                                              "set, sweep, ensemble, timeseries or db), got {}",
                                              describe(item.first)));
    else if (!kStudyKeys.contains(*k))
      p.add(at(item.first, path),
            fmt::format("unknown study key {} (expected study, description, case, set, sweep, "
                        "ensemble, timeseries or db){}", *k,
                        is_case_key(*k) || suggest_key(*k) != ""
                            ? " — case keys go under set: or sweep:" : ""));
  }
  refuse_duplicate_keys(root, path, p, true);
  for (const char* required : {"study", "case", "sweep"})
    if (!root[required]) p.add({path}, fmt::format("missing key {}:", required));
  p.throw_if_any();

  // The study's own strings; yaml-cpp would read a list or map as nothing and null as "null".
  auto text = [&](const char* key) {
    const YAML::Node n = root[key];
    const std::optional<std::string> v = read_string(n);
    if (!v) {
      Origin o = at(n, path);
      for (const auto& item : root)  // an empty value has no place of its own: its key's
        if (n.IsNull() && item.first.Scalar() == key) o = at(item.first, path);
      p.add(o, fmt::format("{}: expected a string, got {}", key, describe(n)));
    }
    return v.value_or("");
  };
  s.name = text("study");
  if (p.empty() && !is_word(s.name, "_-"))
    p.add(at(root["study"], path),
          fmt::format("study: the name '{}' may use only letters, digits, _ and -", s.name));
  if (root["description"] && !root["description"].IsNull()) s.description = text("description");
  const std::string case_name = text("case");
  if (root["db"]) {
    s.db_path = text("db");
    if (s.db_path.empty() && root["db"].IsScalar())
      p.add(at(root["db"], path), "db: expected a file name, got an empty string");
  }
  p.throw_if_any();
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  s.case_path = (dir / case_name).lexically_normal().string();
  try {
    s.case_text = read_file(s.case_path);
  } catch (const InputError&) {
    std::error_code ec;
    p.add(at(root["case"], path),
          fmt::format("case: cannot read the case file {}{}", s.case_path,
                      std::filesystem::is_directory(s.case_path, ec) ? " (it is a directory)" : ""));
    p.throw_if_any();
  }

  // The base of every job: the case file, then the study's set:, then --set.
  CaseBuilder base;
  base.apply_text(s.case_text, s.case_path);
  if (root["set"]) base.apply_map(root["set"], path);
  for (const auto& a : sets) base.set_argument(a);
  try {
    s.base = base.check();
  } catch (const InputError& e) {
    p.add({}, e.what());
  }
  p.throw_if_any();

  StudyParser parser(s, p, max_jobs);
  const YAML::Node sweep = root["sweep"];
  if (!sweep.IsSequence())
    p.add(at(sweep, path), "sweep: expected a list of blocks (- grid: ..., - zip: ..., ...)");
  else
    for (const auto& block : sweep) parser.block(block);
  if (root["ensemble"]) read_ensemble(root["ensemble"], s, base, p);
  if (root["timeseries"]) read_timeseries(root["timeseries"], s, p);
  p.throw_if_any();
  if (s.boundary) {
    const std::string name = case_keys()[static_cast<size_t>(s.boundary->key)];
    for (const SweepBlock& b : s.blocks)
      if (const auto keys = block_keys(b);
          std::find(keys.begin(), keys.end(), s.boundary->key) != keys.end())
        p.add(b.origin, fmt::format("{} is searched by the boundary block at {}; the other "
                                    "blocks give its design points and cannot sweep it too",
                                    name, s.boundary->origin.place()));
    // Members 0..M-1 of every evaluation are solver.perturbation 0..M-1 (runner/boundary.h).
    if (s.boundary->members > 1) {
      const int perturbation = key_index("solver.perturbation");
      const Origin& bo = s.boundary->origin;
      if (std::find(s.swept.begin(), s.swept.end(), perturbation) != s.swept.end())
        p.add(bo,
              "boundary.members: the sweep also sweeps solver.perturbation; the members of "
              "each evaluation are its values (drop one of the two)");
      if (s.ensemble.members > 0)
        p.add(bo,
              "boundary.members: the study also has an ensemble: key; the members of a "
              "boundary study are given by boundary.members alone (drop ensemble:)");
      if (s.base.solver.perturbation != 0) {
        const Origin* o = base.origin("solver.perturbation");
        p.add(bo, fmt::format("boundary.members: solver.perturbation is also set to {}{}; the "
                              "members of each evaluation are its values 0..{} (drop the set)",
                              s.base.solver.perturbation, o ? " at " + o->place() : "",
                              s.boundary->members - 1));
      }
      if (std::find(s.swept.begin(), s.swept.end(), perturbation) == s.swept.end())
        s.swept.push_back(perturbation);
    }
    // No other block: one design point, the base case.
    if (s.blocks.empty())
      s.blocks.push_back(
          SweepBlock{SweepBlock::Kind::list, {}, {{}}, {}, 0, 0, s.boundary->origin});
  }

  // --set may not fight the sweep.
  for (const std::string& name : s.swept_names())
    if (const Origin* o = base.origin(name); o && o->where.starts_with("--set "))
      p.add(*o, fmt::format("{} is swept by the study; it cannot also be set", name));
  const long long n = s.raw_size();
  if (n == 0) p.add(at(sweep, path), "the study has no jobs");
  if (n > max_jobs)
    p.add(at(sweep, path), fmt::format("the study has {}{} jobs, more than --max-jobs {}",
                                       n == kTooMany ? "over " : "", n, max_jobs));
  else if (s.boundary && saturating_mul(n, s.boundary->max_jobs()) > max_jobs)
    p.add(s.boundary->origin,
          fmt::format("the study's {} design points need up to {} jobs each ({} evaluations of "
                      "{} members), more than --max-jobs {} jobs",
                      n, s.boundary->max_jobs(), s.boundary->max_evaluations(), s.boundary->members,
                      max_jobs));
  p.throw_if_any();
  return s;
}

JobSequence::JobSequence(const Study& study) : study_(study) {
  // Room for the study's jobs, up to 2^21 (64 MB of slots): no rehashing while it is walked.
  seen_.reserve(static_cast<size_t>(std::min(study.raw_size(), 1LL << 21)));
}

void FingerprintSet::reserve(size_t n) {
  if (2 * n <= slots_.size()) return;  // at most half full
  std::vector<std::pair<uint64_t, uint64_t>> old(std::max<size_t>(1024, std::bit_ceil(2 * n)));
  old.swap(slots_);
  size_ = 0;
  for (const auto& g : old)
    if (g.first || g.second) insert(g);
}

bool FingerprintSet::insert(std::pair<uint64_t, uint64_t> f) {
  if (f == std::pair<uint64_t, uint64_t>{0, 0}) return !std::exchange(has_zero_, true);
  if (2 * (size_ + 1) > slots_.size()) reserve(size_ + 1);  // doubles the slots
  const size_t mask = slots_.size() - 1;
  for (size_t i = f.first & mask;; i = (i + 1) & mask) {
    if (slots_[i] == f) return false;
    if (!slots_[i].first && !slots_[i].second) {
      slots_[i] = f;
      ++size_;
      return true;
    }
  }
}

bool JobSequence::next(Job& job) {
  if (taken_ == ahead_.size()) {
    ahead_.clear(), taken_ = 0;
    next(kAhead, ahead_);
    if (ahead_.empty()) return false;
  }
  job = std::move(ahead_[taken_++]);
  return true;
}

// The repeats are found in order (the first of equal cases is the job); making and
// validating the cases, most of a large dry run's time, is not.
bool JobSequence::next(size_t n, std::vector<Job>& out) {
  const long long members = study_.members();
  const size_t wanted = out.size() + n;
  while (taken_ < ahead_.size() && out.size() < wanted) out.push_back(std::move(ahead_[taken_++]));
  std::vector<std::pair<uint64_t, uint64_t>>& fingerprints = fingerprints_;
  std::vector<std::vector<CaseProblem>>& problems = problems_;
  while (out.size() < wanted) {
    // Made in place at the end of out; the repeats are then removed.
    const size_t first = out.size();
    while (out.size() < wanted && block_ < study_.blocks.size()) {
      if (local_ >= saturating_mul(study_.blocks[block_].size(), members)) {
        ++block_, local_ = 0;
        continue;
      }
      Job& job = out.emplace_back();
      job.block = static_cast<int>(block_);
      job.local = local_++;
    }
    const size_t made = out.size() - first;
    if (made == 0) return false;
    fingerprints.resize(made);
    problems.assign(made, {});
#pragma omp parallel for schedule(static) num_threads(2) if (made >= kAhead)
    for (long i = 0; i < static_cast<long>(made); ++i) {
      Job& job = out[first + static_cast<size_t>(i)];
      job.value = study_.base;
      apply_job(study_, study_.blocks[static_cast<size_t>(job.block)], job.local, job.value);
      fingerprints[static_cast<size_t>(i)] = case_fingerprint(job.value);
      problems[static_cast<size_t>(i)] = validate(job.value);
    }
    size_t kept = first;
    for (size_t i = 0; i < made; ++i) {
      if (i + 16 < made) seen_.prefetch(fingerprints[i + 16]);  // the set is larger than the caches
      Job& job = out[first + i];
      if (!seen_.insert(fingerprints[i])) {
        ++repeats_;
        continue;
      }
      if (!problems[i].empty()) throw_invalid(job, problems[i]);
      job.index = unique_++;
      if (job.local % members == 0) ++points_;  // a design point's first member (repeated together)
      job.point = points_ - 1;
      if (kept != first + i) out[kept] = std::move(job);
      ++kept;
    }
    out.erase(out.begin() + static_cast<std::ptrdiff_t>(kept), out.end());
  }
  return block_ < study_.blocks.size();
}

// A bound broken by the combination is reported at the first value this job sweeps.
void JobSequence::throw_invalid(const Job& job, const std::vector<CaseProblem>& problems) const {
  const SweepBlock& b = study_.blocks[static_cast<size_t>(job.block)];
  std::string values;
  for (const auto& [key, value] : job_parameters(study_, job.value))
    values += fmt::format("{}{} = {}", values.empty() ? "" : ", ", key, value);
  std::string all;
  for (const auto& prob : problems) {
    const int k = key_index(prob.key);
    const bool swept = std::find(study_.swept.begin(), study_.swept.end(), k) != study_.swept.end();
    const Origin o = origin_in_block(b, job.local / study_.members(), swept ? k : study_.swept.front());
    if (!all.empty()) all += '\n';
    all += o.prefix() + fmt::format("{}: {} (in job {}: {})", prob.key, prob.message, unique_, values);
  }
  throw InputError(all);
}

Case JobSequence::job_at(int block, long long local) const {
  Case c = study_.base;
  apply_job(study_, study_.blocks[static_cast<size_t>(block)], local, c);
  return c;
}

std::vector<std::pair<std::string, std::string>> job_parameters(const Study& s, const Case& c) {
  std::vector<std::pair<std::string, std::string>> out;
  for (int k : s.swept) out.emplace_back(case_keys()[static_cast<size_t>(k)], key_json(c, k));
  return out;
}

}  // namespace cyclo
