#include "runner/case_file.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <fstream>
#include <sstream>

#include "engine/sha256.h"
#include "runner/errors.h"
#include "runner/splitmix.h"
#include "runner/yaml_load.h"

namespace cyclo {

namespace {

// Never bumped: that would rename every job. A value whose meaning changes gets a tag
// (meaning_tags), so that only the jobs using it get new ids.
constexpr int kIdentityFormat = 1;

// The edit distance of a and b, or `limit` when it is at least that. It is at least their
// difference in length, so a long unknown name (a fuzzed input of kilobytes) is compared with
// no name rather than in time of its length times every name.
size_t edit_distance(std::string_view a, std::string_view b, size_t limit) {
  if (std::max(a.size(), b.size()) - std::min(a.size(), b.size()) >= limit) return limit;
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

constexpr const char* kProfileForms =
    "a number, or one of {ramp: {start: S, end: S, from: V, to: V}}, {sine: {mean: V, "
    "amplitude: V, frequency: HZ, phase: RAD}}, {table: [[S, V], ...]}, {steps: {values: "
    "[V, ...], times: [S, ...], transition: S}}";

// The form of each profile shape, as messages say what was expected.
std::string profile_form(std::string_view shape) {
  if (shape == "ramp") return "a ramp {start: S, end: S, from: V, to: V}";
  if (shape == "sine") return "a sine {mean: V, amplitude: V, frequency: HZ, phase: RAD (or none)}";
  if (shape == "steps") return "steps {values: [V, ...], times: [S, ...], transition: S}";
  return "a table [[S, V], ...] of points (t, value)";
}

// A profile's fields by name: each read once; the first problem, as what was expected.
class Fields {
 public:
  Fields(const YAML::Node& map, std::string_view shape) : map_(map), form_(profile_form(shape)) {}
  void number(const char* name, double& out, bool required = true) {
    used_.push_back(name);
    const YAML::Node n = map_[name];
    if (!n) {
      if (required) fail(fmt::format("{} is missing", name));
    } else if (!read_number(n, out)) {
      fail(fmt::format("{} must be a number{}", name,
                       out_of_range_number(n) ? " that a double holds" : ""));
    }
  }
  void numbers(const char* name, std::vector<double>& out) {
    used_.push_back(name);
    const YAML::Node n = map_[name];
    out.clear();
    if (n && n.IsSequence())
      for (const auto& item : n) {
        double x = 0;
        if (!read_number(item, x)) break;
        out.push_back(x);
      }
    if (!n || !n.IsSequence() || n.size() == 0 || out.size() != n.size())
      fail(fmt::format("{} must be a list of numbers", name));
  }
  // "" when every field was known and read, else what was expected.
  std::string finish() {
    for (const auto& item : map_) {
      const std::string k = item.first.IsScalar() ? item.first.Scalar() : describe(item.first);
      if (std::find(used_.begin(), used_.end(), k) == used_.end())
        fail(fmt::format("unknown field {}", k));
    }
    return problem_.empty() ? "" : fmt::format("{} ({})", form_, problem_);
  }

 private:
  void fail(std::string m) {
    if (problem_.empty()) problem_ = std::move(m);
  }
  const YAML::Node& map_;
  std::string form_;
  std::vector<std::string> used_;
  std::string problem_;
};

// A time profile: a number, or a map of one shape.
std::string convert_profile(const YAML::Node& v, TimeProfile& out) {
  using Shape = TimeProfile::Shape;
  double x = 0;
  if (read_number(v, x)) {
    out = TimeProfile(x);
    return "";
  }
  if (out_of_range_number(v)) return number_expected(v, "a number");
  const std::optional<std::string> name =
      v.IsMap() && v.size() == 1 ? read_string(v.begin()->first) : std::nullopt;
  if (!name || (*name != "ramp" && *name != "sine" && *name != "table" && *name != "steps"))
    return kProfileForms;
  const YAML::Node body = v.begin()->second;
  TimeProfile p;
  if (*name == "table") {
    p.shape = Shape::table;
    if (!body.IsSequence() || body.size() == 0) return profile_form("table");
    for (const auto& point : body) {
      double t = 0, y = 0;
      if (!point.IsSequence() || point.size() != 2 || !read_number(point[0], t) ||
          !read_number(point[1], y))
        return fmt::format("{} ({} is not a point)", profile_form("table"), describe(point));
      p.t.push_back(t), p.v.push_back(y);
    }
    out = std::move(p);
    return "";
  }
  if (!body.IsMap()) return profile_form(*name);
  Fields f(body, *name);
  if (*name == "ramp") {
    p.shape = Shape::ramp;
    p.t.resize(2), p.v.resize(2);
    f.number("start", p.t[0]), f.number("end", p.t[1]), f.number("from", p.v[0]),
        f.number("to", p.v[1]);
  } else if (*name == "sine") {
    p.shape = Shape::sine;
    f.number("mean", p.mean), f.number("amplitude", p.amplitude),
        f.number("frequency", p.frequency), f.number("phase", p.phase, false);
  } else {
    p.shape = Shape::steps;
    f.numbers("values", p.v), f.numbers("times", p.t), f.number("transition", p.transition);
  }
  std::string problem = f.finish();
  if (problem.empty()) out = std::move(p);
  return problem;
}

// Converts `v` to the type of `member`; returns "" or what was expected.
template <class T>
std::string convert(const YAML::Node& v, T& member) {
  double x = 0;
  if constexpr (std::is_same_v<T, TimeProfile>) {
    return convert_profile(v, member);
  } else if constexpr (std::is_same_v<T, PerSleeve>) {
    constexpr const char* kExpected = "a number (for every sleeve) or a list of numbers, one per sleeve";
    if (read_number(v, x)) {
      member.values = {x};
    } else if (v.IsSequence() && v.size() > 0) {
      std::vector<double> values;
      for (const auto& item : v) {
        if (!read_number(item, x)) return number_expected(item, kExpected);
        values.push_back(x);
      }
      member.values = std::move(values);
    } else {
      return number_expected(v, kExpected);
    }
  } else if constexpr (std::is_same_v<T, double>) {
    if (!read_number(v, x)) return number_expected(v, "a number");
    member = x;
  } else if constexpr (std::is_same_v<T, int>) {
    if (!read_number(v, x) || x != std::floor(x) || std::fabs(x) > 2e9)
      return number_expected(v, "an integer");
    member = static_cast<int>(x);
  } else if constexpr (std::is_same_v<T, std::optional<double>>) {
    if (v.IsNull()) {  // a quoted "null" is a string
      member.reset();
    } else {
      if (!read_number(v, x)) return number_expected(v, "a number or null");
      member = x;
    }
  } else if constexpr (std::is_same_v<T, std::array<double, 2>>) {
    double a = 0, b = 0;
    if (!v.IsSequence() || v.size() != 2 || !read_number(v[0], a) || !read_number(v[1], b))
      return v.IsSequence() && v.size() == 2
                 ? number_expected(out_of_range_number(v[0]) ? v[0] : v[1],
                                   "a list of two numbers [begin, end]")
                 : "a list of two numbers [begin, end]";
    member = {a, b};
  } else {  // an enumeration
    auto names = enum_names(member);
    const std::string s = v.IsScalar() ? v.Scalar() : "";
    for (size_t i = 0; i < names.size(); ++i)
      if (s == names[i]) {
        member = static_cast<T>(i);
        return "";
      }
    std::string list;
    for (auto n : names) list += fmt::format("{}{}", list.empty() ? "" : " | ", n);
    return "one of " + list;
  }
  return "";
}

// Shortest round-trip form, as JSON numbers.
std::string number_json(double x) { return fmt::format("{}", x); }

std::string numbers_json(const std::vector<double>& v) {
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out += ',';
    out += number_json(v[i]);
  }
  return out + "]";
}

// A profile as JSON: a constant as its number (what it was before profiles existed), a
// shape with every field, in a fixed order.
std::string profile_json(const TimeProfile& p) {
  using Shape = TimeProfile::Shape;
  switch (p.shape) {
    case Shape::constant:
      return number_json(p.value);
    case Shape::ramp:
      return fmt::format("{{\"ramp\":{{\"start\":{},\"end\":{},\"from\":{},\"to\":{}}}}}",
                         number_json(p.t[0]), number_json(p.t[1]), number_json(p.v[0]),
                         number_json(p.v[1]));
    case Shape::sine:
      return fmt::format(
          "{{\"sine\":{{\"mean\":{},\"amplitude\":{},\"frequency\":{},\"phase\":{}}}}}",
          number_json(p.mean), number_json(p.amplitude), number_json(p.frequency),
          number_json(p.phase));
    case Shape::table: {
      std::string points;
      for (size_t i = 0; i < p.t.size(); ++i)
        points += fmt::format("{}[{},{}]", i ? "," : "", number_json(p.t[i]), number_json(p.v[i]));
      return fmt::format("{{\"table\":[{}]}}", points);
    }
    case Shape::steps:
      return fmt::format("{{\"steps\":{{\"values\":{},\"times\":{},\"transition\":{}}}}}",
                         numbers_json(p.v), numbers_json(p.t), number_json(p.transition));
  }
  return "";
}

template <class T>
std::string value_json(const T& v) {
  if constexpr (std::is_same_v<T, TimeProfile>) {
    return profile_json(v);
  } else if constexpr (std::is_same_v<T, PerSleeve>) {
    // The canonical form: one number for all sleeves (0 for none), else the list.
    const std::vector<double> c = v.canonical();
    return c.size() > 1 ? numbers_json(c) : number_json(c.empty() ? 0.0 : c[0]);
  } else if constexpr (std::is_same_v<T, double>) {
    return number_json(v);
  } else if constexpr (std::is_same_v<T, int>) {
    return std::to_string(v);
  } else if constexpr (std::is_same_v<T, std::optional<double>>) {
    return v ? number_json(*v) : "null";
  } else if constexpr (std::is_same_v<T, std::array<double, 2>>) {
    return fmt::format("[{},{}]", number_json(v[0]), number_json(v[1]));
  } else {
    return fmt::format("\"{}\"", enum_name(v));
  }
}

}  // namespace

std::string Origin::prefix() const {
  const std::string p = place();
  return p.empty() ? "" : p + ": ";
}

std::string Origin::place() const {
  return line > 0 ? fmt::format("{}:{}:{}", where, line, column) : where;
}

std::string duplicate_key(std::string_view key, const Origin& first) {
  if (first.line == 0) return fmt::format("duplicate key {}", key);
  return fmt::format("duplicate key {} (also at line {}, column {})", key, first.line,
                     first.column);
}

Origin origin_of(const YAML::Node& node, const std::string& file) {
  const YAML::Mark m = node.Mark();
  if (m.line < 0) return {file};
  return {file, m.line + 1, m.column + 1};
}

namespace {
// yaml-cpp's tags: "?" for a plain scalar, "!" for a quoted one.
bool is_plain_or_numeric(const YAML::Node& v) {
  const std::string& tag = v.Tag();
  return tag == "?" || tag == "tag:yaml.org,2002:int" || tag == "tag:yaml.org,2002:float";
}
}  // namespace

std::string describe(const YAML::Node& v) {
  if (v.IsScalar())
    return fmt::format("{}\"{}\"", is_plain_or_numeric(v) ? "" : "the string ", v.Scalar());
  if (v.IsSequence()) return "a list";
  if (v.IsMap()) return "a map";
  return "nothing";
}

std::optional<std::string> read_string(const YAML::Node& v) {
  if (!v.IsScalar()) return std::nullopt;
  return v.Scalar();
}

bool out_of_range_number(const YAML::Node& v) {
  if (!v.IsScalar() || !is_plain_or_numeric(v)) return false;
  std::string_view text = v.Scalar();
  if (text.starts_with('+')) text.remove_prefix(1);
  double x = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), x);
  return r.ec == std::errc::result_out_of_range && r.ptr == text.data() + text.size();
}

std::string number_expected(const YAML::Node& v, std::string_view what) {
  if (!out_of_range_number(v)) return std::string(what);
  return fmt::format("{} that a double holds (0, or a magnitude from 4.9e-324 to 1.8e308)", what);
}

bool read_number(const YAML::Node& v, double& out) {
  // yaml-cpp refuses 1e400 but reads 1e-5000 as 0: both are out of range.
  if (!v.IsScalar() || !is_plain_or_numeric(v) || out_of_range_number(v)) return false;
  try {
    out = v.as<double>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

bool read_integer(const YAML::Node& v, long long& out) {
  if (!v.IsScalar() || !is_plain_or_numeric(v)) return false;
  try {
    out = v.as<long long>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

std::string nearest_name(std::string_view name, std::span<const std::string> names) {
  std::string best;
  size_t best_d = std::max<size_t>(1, name.size() / 3) + 1;  // a slip, not another word
  for (const auto& n : names) {
    const size_t d = edit_distance(name, n, best_d);
    if (d < best_d && n != name) best_d = d, best = n;
  }
  return best;
}

const std::vector<std::string>& case_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k;
    Case c;
    for_each_key(c, [&](std::string_view key, auto&) { k.emplace_back(key); });
    return k;
  }();
  return keys;
}

bool is_case_key(std::string_view key) {
  const auto& keys = case_keys();
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

bool is_case_section(std::string_view name) {
  for (const auto& k : case_keys())
    if (k.size() > name.size() && k.starts_with(name) && k[name.size()] == '.') return true;
  return false;
}

std::string suggest_key(std::string_view key) {
  std::string best;
  size_t best_d = std::max<size_t>(3, key.size() / 4) + 1;
  auto consider = [&](std::string_view candidate) {
    if (candidate == key) return;
    size_t d = edit_distance(key, candidate, best_d);
    if (d < best_d) best_d = d, best = candidate;
  };
  for (const auto& k : case_keys()) {
    consider(k);
    for (size_t dot = k.find('.'); dot != std::string::npos; dot = k.find('.', dot + 1))
      consider(std::string_view(k).substr(0, dot));
    // A key written under the wrong section ("solver.points") still finds its name.
    std::string_view leaf = std::string_view(k).substr(k.rfind('.') + 1);
    std::string_view key_leaf = key.substr(key.rfind('.') + 1);
    if (leaf == key_leaf && best.empty() && k != key) best = k;
  }
  return best;
}

void CaseBuilder::problem(const Origin& at, std::string message) {
  problems_.push_back(at.prefix() + message);
}

const Origin* CaseBuilder::origin(std::string_view key) const {
  auto it = origins_.find(key);
  return it == origins_.end() ? nullptr : &it->second;
}

void CaseBuilder::set(std::string_view key, const YAML::Node& value, const Origin& origin) {
  bool found = false;
  for_each_key(case_, [&](std::string_view k, auto& member) {
    if (k != key) return;
    found = true;
    // One file setting a key twice (profile.points and profile: {points}) is a slip: a
    // later file or --set overriding it is not.
    if (const Origin* first = this->origin(key);
        first && first->line > 0 && first->where == origin.where) {
      problem(origin, duplicate_key(key, *first));
      return;
    }
    std::string expected = convert(value, member);
    if (!expected.empty())
      problem(origin, fmt::format("{}: expected {}, got {}", key, expected, describe(value)));
    else
      origins_[std::string(key)] = origin, last_ = origin, last_key_ = key;
  });
  if (found) return;
  std::string hint = suggest_key(key);
  problem(origin, fmt::format("unknown key {}{}", key,
                              hint.empty() ? "" : fmt::format(" — did you mean {}?", hint)));
}

void CaseBuilder::apply_map(const YAML::Node& map, const std::string& file,
                            std::string_view prefix) {
  apply(map, file, prefix, true);
}

void CaseBuilder::apply(const YAML::Node& map, const std::string& where, std::string_view prefix,
                        bool positions) {
  auto at = [&](const YAML::Node& n) { return positions ? origin_of(n, where) : Origin{where}; };
  if (!map.IsMap()) {
    problem(at(map), fmt::format("expected a map of case keys{}, got {}",
                                 prefix.empty() ? "" : fmt::format(" under {}", prefix),
                                 describe(map)));
    return;
  }
  // yaml-cpp keeps both entries of a key written twice in one map; YAML forbids it.
  std::map<std::string, Origin, std::less<>> seen;
  for (const auto& item : map) {
    const std::optional<std::string> name = read_string(item.first);
    if (!name) {
      problem(at(item.first), fmt::format("expected a key name{}, got {}",
                                          prefix.empty() ? "" : fmt::format(" under {}", prefix),
                                          describe(item.first)));
      continue;
    }
    const std::string key = prefix.empty() ? *name : fmt::format("{}.{}", prefix, *name);
    if (auto [first, inserted] = seen.emplace(*name, at(item.first)); !inserted) {
      problem(at(item.first), duplicate_key(key, first->second));
      continue;
    }
    if (is_case_key(key))  // an empty value has no place of its own: its key's
      set(key, item.second, at(item.second.IsNull() ? item.first : item.second));
    else if (is_case_section(key))
      apply(item.second, where, key, positions);
    else
      set(key, item.second, at(item.first));  // reports the unknown key
  }
}

void CaseBuilder::apply_text(const std::string& text, const std::string& file) {
  YAML::Node root;
  try {
    root = load_yaml(text);
  } catch (const YAML::Exception& e) {
    problem({file, e.mark.line + 1, e.mark.column + 1}, yaml_problem(e));
    return;
  }
  if (root.IsNull())  // no text, or only comments
    problem({file}, "the file is empty, expected a map of case keys");
  else
    apply_map(root, file);
}

void CaseBuilder::set_argument(std::string_view assignment) {
  const Origin origin{fmt::format("--set {}", assignment)};
  const size_t eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    problem(origin, "expected KEY=VALUE, e.g. --set profile.points=600");
    return;
  }
  YAML::Node value;
  try {
    value = load_yaml(std::string(assignment.substr(eq + 1)));
  } catch (const YAML::Exception& e) {
    problem(origin, "the value: " + yaml_problem(e));
    return;
  }
  const std::string_view key = assignment.substr(0, eq);
  if (is_case_section(key)) {  // a section takes a map of its keys, as in a file
    if (value.IsMap()) {
      apply(value, origin.where, key, false);
    } else {
      const std::vector<std::string> keys = case_keys();
      const std::string example = *std::find_if(keys.begin(), keys.end(), [&](const auto& k) {
        return k.starts_with(key) && k[key.size()] == '.';
      });
      problem(origin, fmt::format("{} is a section: expected a map of its keys ({}={{{}: ...}}) "
                                  "or a dotted key ({}=...), got {}",
                                  key, key, example.substr(key.size() + 1), example,
                                  describe(value)));
    }
    return;
  }
  set(key, value, origin);
}

const Case& CaseBuilder::check() {
  if (problems_.empty()) {
    for (const auto& p : validate(case_)) {
      auto it = origins_.find(p.key);
      // A default made invalid by another key is reported where that key was last set.
      if (it != origins_.end())
        problem(it->second, fmt::format("{}: {}", p.key, p.message));
      else
        problem(last_, fmt::format("{}: {} (the default, made invalid by {})", p.key, p.message,
                                   last_key_));
    }
  }
  if (!problems_.empty()) {
    std::string all;
    for (const auto& p : problems_) {
      if (!all.empty()) all += '\n';
      all += p;
    }
    throw InputError(all);
  }
  return case_;
}

std::string read_file(const std::string& path, std::string_view what) {
  std::error_code ec;
  // A directory opens as a stream that reads nothing.
  if (std::filesystem::is_directory(path, ec))
    throw InputError(fmt::format("{}: is a directory, expected {}", path, what));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot read the file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Case parse_case(const std::string& text, const std::string& label) {
  CaseBuilder b;
  b.apply_text(text, label);
  return b.check();
}

Case load_case(const std::string& path, std::span<const std::string> sets) {
  CaseBuilder b;
  b.apply_text(read_file(path, "a case file (YAML)"), path);
  for (const auto& s : sets) b.set_argument(s);
  return b.check();
}

namespace {

// The keys of the canonical JSON: each dotted name split into the objects it nests in, in
// for_each_key order (made once: the parts' addresses stay).
const std::vector<std::vector<std::string>>& key_parts() {
  static const std::vector<std::vector<std::string>> table = [] {
    std::vector<std::vector<std::string>> out;
    for (const std::string& key : case_keys()) {
      std::vector<std::string>& parts = out.emplace_back();
      for (size_t start = 0;;) {
        const size_t dot = key.find('.', start);
        parts.push_back(key.substr(start, dot - start));
        if (dot == std::string::npos) break;
        start = dot + 1;
      }
    }
    return out;
  }();
  return table;
}

// Nested JSON of (parts, value text) entries in for_each_key order: keys come grouped by
// section, so nesting is a matter of opening and closing objects where the prefix changes.
class NestedJson {
 public:
  // Writes into `out`, whose capacity a caller may keep from one case to the next.
  explicit NestedJson(std::string& out) : out_(out) { out_ = "{"; }
  // parts: of key_parts(), which outlive this.
  void add(const std::vector<std::string>& parts, std::string_view value) {
    size_t common = 0;
    while (common < open_.size() && common + 1 < parts.size() && *open_[common] == parts[common])
      ++common;
    while (open_.size() > common) out_ += '}', open_.pop_back();
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      if (!first_) out_ += ',';
      out_ += '"', out_ += parts[i], out_ += "\":{";
      open_.push_back(&parts[i]);
      first_ = true;
    }
    if (!first_) out_ += ',';
    out_ += '"', out_ += parts.back(), out_ += "\":", out_ += value;
    first_ = false;
  }
  void finish() {
    while (!open_.empty()) out_ += '}', open_.pop_back();
    out_ += '}';
  }

 private:
  std::string& out_;
  std::vector<const std::string*> open_;
  bool first_ = true;
};

// Members held by their bytes (a sweep value, KeyValue); the others hold lists.
template <class T>
constexpr bool kByteMember = std::is_trivially_copyable_v<T>;

// The same value: the same bytes, or (per-sleeve lists, time profiles) the same canonical form.
template <class T>
bool same_value(const T& a, const T& b) {
  if constexpr (kByteMember<T>)
    return std::memcmp(&a, &b, sizeof(T)) == 0;
  else
    return a == b;
}

// Whether key k with this value leaves the identity form.
template <class T>
bool left_out(std::string_view key, const T& member) {
  if (is_output_key(key)) return true;
  if (!is_later_key(key)) return false;
  static const Case defaults;
  bool at_default = false;
  for_each_key(defaults, [&](std::string_view k, const auto& d) {
    if constexpr (std::is_same_v<std::decay_t<decltype(d)>, T>)
      if (k == key) at_default = same_value(d, member);
  });
  return at_default;
}

// Tags of values whose meaning changed after identity format 1, so that only the jobs
// using them get new ids.
std::string meaning_tags(const Case& c) {
  std::string tags;
  // Since issue 15 single means all of eqs. 1 and 4-7 in float, t +- h included (before: the
  // sampled coordinates only).
  if (c.profile.fd_precision == Precision::single) tags += "\nprofile.fd_precision: single@2";
  return tags;
}

}  // namespace

std::string case_json(const Case& c, bool identity) {
  std::string text;
  NestedJson out(text);
  size_t k = 0;
  for_each_key(c, [&](std::string_view key, const auto& member) {
    const auto& parts = key_parts()[k++];
    if (identity && left_out(key, member)) return;
    out.add(parts, value_json(member));
  });
  out.finish();
  return text;
}

std::string job_hash(const Case& c) { return job_hash(c, case_json(c, true)); }

std::string job_hash(const Case& c, std::string_view identity_json) {
  Sha256 h;
  h.update(fmt::format("cyclo-case-v{}\n", kIdentityFormat));
  h.update(identity_json);
  h.update(meaning_tags(c));
  return h.hex();
}

namespace {
// Whether a case's member holds the base's value (per-sleeve lists and time profiles by
// their canonical form, the others by their bytes).
template <class Entry, class T>
bool same_as_base(const Entry& entry, const T& member) {
  if constexpr (kByteMember<T>)
    return std::memcmp(entry.base.bytes.data(), &member, sizeof(T)) == 0;
  else if constexpr (std::is_same_v<T, PerSleeve>)
    return member == entry.base_sleeves;
  else
    return member == entry.base_profile;
}
}  // namespace

CaseJsonWriter::CaseJsonWriter(const Case& base, const std::vector<int>& swept) {
  NestedJson id(base_json_);
  int k = 0;
  for_each_key(base, [&](std::string_view key, const auto& member) {
    using T = std::decay_t<decltype(member)>;
    Key entry{&key_parts()[static_cast<size_t>(k)], key_value(base, k), value_json(member),
              is_output_key(key), is_later_key(key), false, 0, 0, {}, {}};
    if constexpr (std::is_same_v<T, PerSleeve>) entry.base_sleeves = member;
    if constexpr (std::is_same_v<T, TimeProfile>) entry.base_profile = member;
    ++k;
    if (!left_out(key, member)) {
      id.add(*entry.parts, entry.base_text);
      entry.in_base = true;
      entry.end = base_json_.size();
      entry.begin = entry.end - entry.base_text.size();
    }
    keys_.push_back(std::move(entry));
  });
  id.finish();
  shared_ = swept.empty() ? 0 : base_json_.size();
  for (int key : swept) {
    const Key& entry = keys_[static_cast<size_t>(key)];
    shared_ = std::min(shared_, entry.in_base ? entry.begin : 0);
  }
  prefix_.update(fmt::format("cyclo-case-v{}\n", kIdentityFormat));
  prefix_.update(std::string_view(base_json_).substr(0, shared_));
}

void CaseJsonWriter::write(const Case& c, std::string& identity, std::string& diff) const {
  NestedJson changed(diff);
  // The identity is the base's text with the values that differ written in, unless the
  // case has another set of keys than the base (a later key at its default in one of them).
  identity.clear();
  size_t copied = 0, k = 0;
  bool same_keys = true;
  for_each_key(c, [&](std::string_view key, const auto& member) {
    const Key& entry = keys_[k++];
    if (entry.output || !same_keys) return;
    if (same_as_base(entry, member)) return;
    const std::string text = value_json(member);
    changed.add(*entry.parts, text);
    if (!entry.in_base || left_out(key, member)) {
      same_keys = false;
      return;
    }
    identity.append(base_json_, copied, entry.begin - copied);
    identity += text;
    copied = entry.end;
  });
  if (same_keys) {
    identity.append(base_json_, copied, std::string::npos);
    changed.finish();
    return;
  }
  // Another set of keys: written out in full.
  NestedJson id(identity), full(diff);
  k = 0;
  for_each_key(c, [&](std::string_view key, const auto& member) {
    const Key& entry = keys_[k++];
    if (entry.output) return;
    const bool same = same_as_base(entry, member);
    const std::string text = same ? entry.base_text : value_json(member);
    if (!same) full.add(*entry.parts, text);
    if (!left_out(key, member)) id.add(*entry.parts, text);
  });
  id.finish();
  full.finish();
}

std::string CaseJsonWriter::job_hash(const Case& c, const std::string& identity) const {
  // A case that differs before the first swept key (a key the study was not told of).
  if (identity.compare(0, shared_, base_json_, 0, shared_) != 0) return cyclo::job_hash(c, identity);
  Sha256 h = prefix_;
  h.update(std::string_view(identity).substr(shared_));
  h.update(meaning_tags(c));
  return h.hex();
}

Case parse_case_diff(const std::string& base_json, const std::string& diff_json,
                     const std::string& label) {
  CaseBuilder b;
  if (!base_json.empty()) b.apply_text(base_json, label + " (its base case)");
  b.apply_text(diff_json, label);
  return b.check();
}

std::string key_json(const Case& c, int k) {
  std::string out;
  int i = 0;
  for_each_key(c, [&](std::string_view, const auto& member) {
    if (i++ == k) out = value_json(member);
  });
  return out;
}

std::string key_json(const Case& c, std::string_view key) {
  std::string out;
  for_each_key(c, [&](std::string_view k, const auto& member) {
    if (k == key) out = value_json(member);
  });
  return out;
}

}  // namespace cyclo

namespace cyclo {

int key_index(std::string_view key) {
  const auto& keys = case_keys();
  auto it = std::find(keys.begin(), keys.end(), key);
  return it == keys.end() ? -1 : static_cast<int>(it - keys.begin());
}

namespace {
// A per-sleeve list or a time profile in its one-number form: the number; else nullopt.
std::optional<double> scalar_form(const PerSleeve& p) {
  const std::vector<double> c = p.canonical();
  if (c.size() > 1) return std::nullopt;
  return c.empty() ? 0.0 : c[0];
}
std::optional<double> scalar_form(const TimeProfile& p) {
  if (!p.constant()) return std::nullopt;
  return p.value;
}
}  // namespace

bool holds_sweep_value(const Case& c, int k) {
  bool scalar = true;
  int i = 0;
  for_each_key(c, [&](std::string_view, const auto& m) {
    using T = std::decay_t<decltype(m)>;
    if constexpr (!kByteMember<T>)
      if (i == k) scalar = scalar_form(m).has_value();
    ++i;
  });
  return scalar;
}

KeyValue key_value(const Case& c, int k) {
  KeyValue v;
  int i = 0;
  for_each_key(c, [&](std::string_view, const auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ != k) return;
    if constexpr (kByteMember<T>) {
      static_assert(sizeof(T) <= sizeof v.bytes);
      std::memcpy(v.bytes.data(), &m, sizeof(T));
    } else {  // the one-number form (holds_sweep_value)
      const double x = scalar_form(m).value_or(0.0);
      std::memcpy(v.bytes.data(), &x, sizeof x);
    }
  });
  return v;
}

void set_key(Case& c, int k, const KeyValue& v) {
  int i = 0;
  for_each_key(c, [&](std::string_view, auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ != k) return;
    if constexpr (kByteMember<T>) {
      std::memcpy(&m, v.bytes.data(), sizeof m);
    } else {
      double x;
      std::memcpy(&x, v.bytes.data(), sizeof x);
      if constexpr (std::is_same_v<T, PerSleeve>)
        m.values = {x};
      else
        m = TimeProfile(x);
    }
  });
}

std::string assign_number(Case& c, int k, double x) {
  std::string expected;
  int i = 0;
  for_each_key(c, [&](std::string_view, auto& m) {
    if (i++ != k) return;
    using T = std::decay_t<decltype(m)>;
    if constexpr (std::is_same_v<T, PerSleeve>) {
      m.values = {x};
    } else if constexpr (std::is_same_v<T, TimeProfile>) {
      m = TimeProfile(x);
    } else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) {
      m = x;
    } else if constexpr (std::is_same_v<T, int>) {
      if (x != std::floor(x) || std::fabs(x) > 2e9)
        expected = fmt::format("an integer, got {}", x);
      else
        m = static_cast<int>(x);
    } else {
      expected = "a value that is not a number (use an explicit list)";
    }
  });
  return expected;
}

std::optional<double> key_number(const Case& c, int k) {
  std::optional<double> x;
  int i = 0;
  for_each_key(c, [&](std::string_view, const auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ != k) return;
    if constexpr (std::is_same_v<T, double> || std::is_same_v<T, int>)
      x = static_cast<double>(m);
    else if constexpr (std::is_same_v<T, std::optional<double>>)
      x = m;
    else if constexpr (!kByteMember<T>)
      x = scalar_form(m);
  });
  return x;
}

bool is_numeric_key(int k) {
  bool numeric = false;
  int i = 0;
  Case c;
  for_each_key(c, [&](std::string_view, auto& m) {
    using T = std::decay_t<decltype(m)>;
    if (i++ == k)
      numeric = std::is_same_v<T, double> || std::is_same_v<T, int> ||
                std::is_same_v<T, std::optional<double>> || !kByteMember<T>;
  });
  return numeric;
}

std::pair<uint64_t, uint64_t> case_fingerprint(const Case& c) {
  // Two multiply-xor lanes over every member's bits, finished by a splitmix64 mix: cheap,
  // since a sweep of 10^6 jobs fingerprints each one. (Output keys are included: a study
  // cannot sweep them, so they never tell its jobs apart.)
  uint64_t a = 0x9e3779b97f4a7c15ull, b = 0xbf58476d1ce4e5b9ull;
  auto add = [&](uint64_t v) {
    a = (a ^ v) * 0xff51afd7ed558ccdull;
    b = ((b + v) * 0xc4ceb9fe1a85ec53ull) ^ (b >> 29);
  };
  auto add_double = [&](double d) {
    uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    add(bits);
  };
  for_each_key(c, [&](std::string_view, const auto& m) {
    using T = std::decay_t<decltype(m)>;
    if constexpr (std::is_same_v<T, double>) {
      add_double(m);
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      add(m.has_value());
      add_double(m.value_or(0.0));
    } else if constexpr (std::is_same_v<T, std::array<double, 2>>) {
      add_double(m[0]), add_double(m[1]);
    } else if constexpr (std::is_same_v<T, PerSleeve>) {  // its canonical form
      const std::vector<double> v = m.values.empty() ? m.values : m.canonical();
      add(v.size());
      for (double x : v) add_double(x);
    } else if constexpr (std::is_same_v<T, TimeProfile>) {
      add(static_cast<uint64_t>(m.shape));
      for (double x : {m.value, m.transition, m.mean, m.amplitude, m.frequency, m.phase})
        add_double(x);
      add(m.t.size());
      for (double x : m.t) add_double(x);
      for (double x : m.v) add_double(x);
    } else {
      add(static_cast<uint64_t>(m));
    }
  });
  return {splitmix64(a), splitmix64(b ^ a)};
}

}  // namespace cyclo
