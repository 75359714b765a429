// Case files: YAML -> cyclo::Case, with every value traced to where it was written
// (file:line:column, or the --set argument), so that a wrong key, type or value is refused
// with a message that names its place, the key and what was expected.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "engine/case.h"
#include "engine/sha256.h"

namespace YAML {
class Node;
}

namespace cyclo {

// Where a value was written: a file and position (1-based), or a label such as "--set x=1".
struct Origin {
  std::string where;
  int line = 0;  // 0: no position
  int column = 0;
  std::string prefix() const;  // "file:line:col: " or "label: "
  std::string place() const;   // "file:line:col" or "label"
};

// Where `node` was written in `file`.
Origin origin_of(const YAML::Node& node, const std::string& file);
// The message for `key` written a second time in a file, `first` the first time.
std::string duplicate_key(std::string_view key, const Origin& first);
// A value as messages name it: "600", the string "600", a list, a map, nothing.
std::string describe(const YAML::Node& v);
// The text of a scalar; nullopt for a list, a map or nothing (yaml-cpp would say "null").
std::optional<std::string> read_string(const YAML::Node& v);
// A number written as one: a scalar without quotes or a !!str tag ("600" and !!str 600 are
// strings). yaml-cpp also takes .inf and .nan, which validate() then refuses. A number
// beyond a double's range is not read: 1e400 (infinite), nor a nonzero 1e-5000 (0).
bool read_number(const YAML::Node& v, double& out);
// Whether `v` is a number written beyond a double's range (see read_number).
bool out_of_range_number(const YAML::Node& v);
// `what` a value expects ("a number"), with the range of a double when `v` is beyond it.
std::string number_expected(const YAML::Node& v, std::string_view what);
// The same for a whole number that fits a long long.
bool read_integer(const YAML::Node& v, long long& out);
// The closest of `names` to a misspelt one, or "" when none is close.
std::string nearest_name(std::string_view name, std::span<const std::string> names);

// A case being assembled from several sources; problems are collected, then reported
// together by check().
class CaseBuilder {
 public:
  explicit CaseBuilder(Case base = {}) : case_(base) {}

  // Applies a YAML map of (nested or dotted) case keys read from `file`.
  void apply_map(const YAML::Node& map, const std::string& file, std::string_view prefix = "");
  // Parses a whole case file's text and applies it.
  void apply_text(const std::string& text, const std::string& file);
  // Sets one key from a YAML scalar/sequence; `origin` is where it was written.
  void set(std::string_view key, const YAML::Node& value, const Origin& origin);
  // Applies "KEY=VALUE" (VALUE parsed as YAML), as given to --set.
  void set_argument(std::string_view assignment);

  // Validates; throws InputError listing every problem found so far.
  const Case& check();
  const Case& value() const { return case_; }

  // The problems found so far (before check()).
  const std::vector<std::string>& problems() const { return problems_; }
  // Records a problem without a key of the case (e.g. a study's own keys).
  void problem(const Origin& at, std::string message);
  // Where `key` was last set, or nullptr when it keeps the base value.
  const Origin* origin(std::string_view key) const;

 private:
  // apply_map; values given through --set have no position of their own.
  void apply(const YAML::Node& map, const std::string& where, std::string_view prefix,
             bool positions);

  Case case_;
  std::map<std::string, Origin, std::less<>> origins_;
  std::vector<std::string> problems_;
  Origin last_;           // where the most recent value was set
  std::string last_key_;  // and its key
};

// Loads a case file and applies --set arguments; throws InputError on any problem.
Case load_case(const std::string& path, std::span<const std::string> sets = {});
// Parses a case from YAML (or JSON) text; `label` names it in messages.
Case parse_case(const std::string& text, const std::string& label);
// Reads a whole file; InputError naming it when it cannot be read or is a directory
// (`what` says what was expected instead, e.g. "a case file (YAML)").
std::string read_file(const std::string& path, std::string_view what = "a file");

// Every case key, in the order of for_each_key.
const std::vector<std::string>& case_keys();
bool is_case_key(std::string_view key);
// True for a section of keys ("profile", "gearbox.backlash").
bool is_case_section(std::string_view name);
// The closest known key to a misspelt one (never the name itself), or "" when none is close.
std::string suggest_key(std::string_view key);

// The fully resolved case as JSON with nested objects in key order and floats in
// shortest round-trip form. The identity form (a job's id is its hash) leaves out the
// output.* keys (they change what is recorded, not what is computed) and the keys added
// after cyclo 0.1.0 while they hold their default (engine/case.h is_later_key); it parses
// back to the same case.
std::string case_json(const Case& c, bool identity = true);
// Job identity: SHA-256 (hex) of the identity JSON with a format version, and a tag for
// each value whose meaning changed since (so that an old result never stands for it).
std::string job_hash(const Case& c);
// The same from the case's case_json(c, true), for callers that keep that text anyway.
std::string job_hash(const Case& c, std::string_view identity_json);

// The case of a job stored as a base case and its difference (JSON texts of
// CaseJsonWriter); `label` names it in messages. Throws InputError.
Case parse_case_diff(const std::string& base_json, const std::string& diff_json,
                     const std::string& label);
// The value of one key as JSON text ("0.0028", "\"fd\"", "null", "[0.25,0.5]").
std::string key_json(const Case& c, std::string_view key);
// The same by the key's index in for_each_key order.
std::string key_json(const Case& c, int k);

}  // namespace cyclo

namespace cyclo {

// Keys by position in for_each_key order, for code that handles many cases quickly.
int key_index(std::string_view key);  // -1 when unknown
// One key's value on its own, without a whole case (a sweep holds one per value): the
// member's bytes (a number, an enum, a flag or a pair of numbers), and for a per-sleeve
// list or a time profile its one-number form (one value for every sleeve, a constant):
// a sweep gives those keys numbers; their lists and profiles are set in a case, a set: or
// --set, or drawn by a tolerance block straight into the case.
struct KeyValue {
  alignas(double) std::array<unsigned char, 16> bytes{};
};
KeyValue key_value(const Case& c, int k);
void set_key(Case& c, int k, const KeyValue& v);
// False when key k holds a list of sleeve values or a time profile, which a KeyValue
// cannot hold.
bool holds_sweep_value(const Case& c, int k);
// Sets a numeric key k (double, integer or optional number) to x; "" or what the key
// expects when it is not numeric or x is not an integer for an integer key.
std::string assign_number(Case& c, int k, double x);
// True when key k holds a number (so that generators such as linspace apply to it).
bool is_numeric_key(int k);
// The value of key k as a number; nullopt when it is not numeric or is null.
std::optional<double> key_number(const Case& c, int k);
// A 128-bit fingerprint of every value of the case: equal for equal cases (for telling
// the jobs of one study apart; the job id is job_hash()).
std::pair<uint64_t, uint64_t> case_fingerprint(const Case& c);

// The canonical JSON of many cases that differ from one base case in a few keys (the jobs
// of a study), fast: the base's text of every key is kept and only keys whose value
// differs are written again.
class CaseJsonWriter {
 public:
  // `swept`: the keys (their for_each_key indices) in which cases will differ from `base`.
  CaseJsonWriter(const Case& base, const std::vector<int>& swept = {});
  const std::string& base_identity() const { return base_json_; }
  // case_json(c, true) and the nested JSON object of the identity keys whose values differ
  // from the base's ("{}" for the base itself). Thread-safe.
  void write(const Case& c, std::string& identity, std::string& diff) const;
  // job_hash(c, identity): the hash of the text before the first swept key, the same for
  // every case, is computed once. Thread-safe.
  std::string job_hash(const Case& c, const std::string& identity) const;

 private:
  struct Key {
    const std::vector<std::string>* parts;  // of the dotted name
    KeyValue base;                   // the base's bytes
    std::string base_text;           // and JSON text
    bool output, later;
    bool in_base;                    // in the base's identity text
    size_t begin = 0, end = 0;       // of its value there
    PerSleeve base_sleeves;          // the base's value of a per-sleeve key
    TimeProfile base_profile;        // or of a time profile
  };
  std::vector<Key> keys_;
  std::string base_json_;
  size_t shared_ = 0;  // bytes of the base's text before the first swept key's value
  Sha256 prefix_;      // the hash state after the format line and those bytes
};
}  // namespace cyclo
