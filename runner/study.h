// A parameter study: a YAML file that names a case and sweeps some of its keys. It expands
// lazily into jobs (one resolved case each), so a study of 10^6 jobs takes constant memory
// but for one fingerprint per unique job. Jobs that repeat inside a study are one job;
// indices count unique jobs in first-appearance order.
//
//   study: h_sensitivity            # [A-Za-z0-9_-]+
//   description: ...
//   case: cases/paper.yaml          # relative to the study file
//   set: {solver.t_end: 0.5}        # overrides for every job
//   sweep:                          # blocks, concatenated
//     - grid: {KEY: VALUES, ...}    # cartesian product, first key outermost
//     - zip: {KEY: VALUES, ...}     # element-wise, equal lengths
//     - list: [{KEY: VALUE, ...}, ...]
//     - centered: {center: {KEY: X}, steps: {KEY: [step, count]}}
//     - random: {samples: N, seed: S, vary: {KEY: {uniform: [a, b]} | {loguniform: [a, b]}}}
//     - tolerance: {samples: N, seed: S, distribution: uniform | normal, vary: {KEY: T}}
//                                   # KEY = its base value + a deviation within +-T (per sleeve
//                                   # for a per-sleeve key; normal: sigma T/3, cut at 3 sigma)
//     - boundary: {key: K, range: [a, b], scale: log|linear, criterion: converged |
//                  {metric: M, above: X} | {metric: M, below: X}, tol: T, members: 1}
//                  # at most one: the other blocks are then design points, each searched
//                  # along K by bisection (runner/boundary.h); members M (odd): each
//                  # evaluation is M jobs, solver.perturbation 0..M-1, the majority decides
//   ensemble: {members: M, first: K}   # optional: every design point runs as members
//                                      # solver.perturbation = K..K+M-1 (K defaults to 0)
//   timeseries: {every: 100, channels: [torque_out, ...]}   # optional
//   db: results.db                  # optional, relative to the current directory
//
// VALUES: a list, a single value, {linspace: [a, b, n]}, {logspace: [a, b, n]} (values, not
// exponents) or {range: [start, stop, step]} (stop excluded). Generated values are the
// decimals a user would have typed where they lie that close (typed_decimal).
//
// An ensemble (MODEL.md §10) is one more swept key, solver.perturbation, appended to the
// study's swept keys and walked innermost: the members of a design point (the values of
// the other swept keys) are consecutive jobs.
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "engine/case.h"
#include "runner/case_file.h"

namespace cyclo {

// One key set to one value by a sweep; `origin` is where the value was written.
struct Assignment {
  int key = -1;
  KeyValue value;
  Origin origin;
};

struct SweepBlock {
  enum class Kind { grid, zip, list, centered, random, tolerance } kind;
  // grid / zip: one axis per key, each a list of values.
  std::vector<std::vector<Assignment>> axes;
  // list: one entry per job; centered: the center (entries[0]) then one entry per step.
  std::vector<std::vector<Assignment>> entries;
  // random (Latin hypercube): per variable its key, distribution and bounds; tolerance:
  // its key and tolerance T (hi), normal or uniform (log).
  struct Variable {
    int key;
    bool log;
    double lo, hi;
    Origin origin;
  };
  std::vector<Variable> variables;
  long long samples = 0;
  uint64_t seed = 0;
  Origin origin;
  long long size() const;
};

// A boundary: block: where a criterion changes along one key, found by bisection for every
// design point (runner/boundary.h). Not a block of jobs: its evaluations are decided as
// the run goes.
struct BoundarySpec {
  int key = -1;                  // a real-valued key
  double low = 0, high = 0;      // the bracket, low < high (positive for log)
  bool log = false;              // scale: bisect ln(key) instead of the key
  std::string metric;            // the criterion's metric
  enum class Test { is_one, above, below } test = Test::is_one;
  double threshold = 0;          // for above / below
  double tol = 0;                // stop width: absolute (linear) or relative (log)
  int members = 1;               // odd: each evaluation is members jobs, the majority decides
  Origin origin;
  // Widths in the search's scale: high - low or ln(high / low), and tol or ln(1 + tol).
  double range_in_scale() const;
  double tol_in_scale() const;
  // Bisections after the two ends: the smallest k with range / 2^k <= tol.
  int bisections() const;
  int max_evaluations() const { return 2 + bisections(); }
  // The jobs of a design point: members of every evaluation.
  long long max_jobs() const { return static_cast<long long>(max_evaluations()) * members; }
};

struct TimeseriesRequest {
  int every = 0;                      // 0: no time series stored
  std::vector<std::string> channels;  // empty: all
};

// ensemble: {members: M, first: K}; members 0 when the study has none.
struct Ensemble {
  int members = 0;
  int first = 0;
};

struct Study {
  std::string name;
  std::string description;
  std::string path;       // the study file
  std::string yaml_text;  // its text
  std::string case_path;  // resolved
  std::string case_text;
  std::vector<std::string> sets;  // --set overrides of this run (the study's own set: is in yaml_text)
  std::string db_path;            // study's db: (relative to the current directory) or ""
  TimeseriesRequest timeseries;
  Case base;                                            // case file + set + --set
  std::vector<SweepBlock> blocks;  // with a boundary: the design points
  std::optional<BoundarySpec> boundary;
  std::vector<int> swept;  // swept keys, first-appearance order (solver.perturbation last
                           // in an ensemble)
  Ensemble ensemble;
  // Jobs per design point of the sweep: the members of an ensemble, else 1.
  long long members() const { return ensemble.members > 0 ? ensemble.members : 1; }

  long long raw_size() const;  // jobs before removing repeats
  std::vector<std::string> swept_names() const;
  std::string definition_sha256() const;
  std::string sets_json() const;
};

// Reads and checks a study; InputError with file:line:column on any problem. `max_jobs`
// bounds raw_size().
Study load_study(const std::string& path, std::span<const std::string> sets = {},
                 long long max_jobs = 1'000'000);
// The same from the file's text; `path` names it in messages, and case: is relative to it.
Study parse_study(std::string yaml_text, const std::string& path, std::span<const std::string> sets = {},
                  long long max_jobs = 1'000'000);

// A generated value as a user would have typed it: the shortest decimal of at most 8
// significant digits within 1e-12 relative of x (logspace's 0.010000000000000005 is 0.01,
// 0.1 + 2 * 0.1 is 0.3), else x itself (1/3 stays 0.3333333333333333). Deterministic: the
// candidates are fmt's correctly rounded digits read back by from_chars.
double typed_decimal(double x);

struct Job {
  long long index = 0;  // among the study's unique jobs
  long long point = 0;  // its design point, among the study's unique ones (= index without
                        // an ensemble)
  Case value;
  // Where the sweep made it: its block and its index in the block (for job_at()).
  int block = 0;
  long long local = 0;
};

// A set of case fingerprints (the repeat check of JobSequence): open addressing on the
// fingerprint's own bits (it is a hash already), 16 bytes a case, no allocation per insert.
class FingerprintSet {
 public:
  void reserve(size_t n);                        // room for n without growing
  bool insert(std::pair<uint64_t, uint64_t> f);  // false: already in
  size_t size() const { return size_ + has_zero_; }
  void prefetch(std::pair<uint64_t, uint64_t> f) const {  // the slot an insert reads first
    if (!slots_.empty()) __builtin_prefetch(&slots_[f.first & (slots_.size() - 1)]);
  }

 private:
  std::vector<std::pair<uint64_t, uint64_t>> slots_;  // {0, 0}: empty
  size_t size_ = 0;                                   // in slots_
  bool has_zero_ = false;                             // the fingerprint {0, 0} itself
};

// Walks a study's unique jobs in order. next() returns false at the end; every job is
// validated and a bad one throws InputError naming the sweep value's place.
class JobSequence {
 public:
  explicit JobSequence(const Study& study);
  bool next(Job& job);
  // Appends the next n unique jobs (fewer at the end) to out, the same as n calls of
  // next(Job&) (which makes them a batch of this at a time, ahead): made and validated on
  // two threads; false once the sequence is over.
  bool next(size_t n, std::vector<Job>& out);
  // Jobs skipped as repeats so far (next(Job&) makes its jobs a batch ahead: all of them
  // once the sequence is over), and jobs given so far.
  long long repeats() const { return repeats_; }
  long long unique() const { return unique_ - static_cast<long long>(ahead_.size() - taken_); }
  // The case of a job next() gave, from its block and local index (validated then).
  Case job_at(int block, long long local) const;

 private:
  [[noreturn]] void throw_invalid(const Job& job, const std::vector<CaseProblem>& problems) const;
  const Study& study_;
  size_t block_ = 0;
  long long local_ = 0;
  long long unique_ = 0;
  long long points_ = 0;
  long long repeats_ = 0;
  FingerprintSet seen_;  // of the cases given so far
  // next(Job&) hands out jobs made a batch at a time (on two threads, as next(n, out)).
  std::vector<Job> ahead_;
  size_t taken_ = 0;
  std::vector<std::pair<uint64_t, uint64_t>> fingerprints_;
  std::vector<std::vector<CaseProblem>> problems_;
};

// The swept values of a job as (key, JSON) pairs, in the study's order.
std::vector<std::pair<std::string, std::string>> job_parameters(const Study& s, const Case& c);

}  // namespace cyclo
