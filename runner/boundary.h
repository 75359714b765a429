// The bisection of a `boundary:` block (runner/study.h) for one design point: where its
// criterion changes along one key.
//
// Design note. A search is a function of the criterion's stored values alone, driven by
// the runner in rounds: its first round evaluates both ends of the range, each later one
// the midpoint of the bracket in the search's scale, until it has made spec.bisections()
// of them (so at most spec.max_evaluations() evaluations). An evaluation is spec.members
// jobs, solver.perturbation k = 0..M-1 (M odd), and the criterion holds there when it holds
// for the majority of them: for an above/below test that is the test on the members' median
// value. Member k of evaluation e of the design point of index d is the study's job index
// (d * max_evaluations() + e) * M + k, a place that depends neither on the order in which
// jobs finish nor on -j (M = 1: d * max_evaluations() + e); a run again replays the stored
// values round by round and simulates only what is missing. With a binary criterion every
// midpoint agrees with one end of its bracket, so monotonicity can only be contradicted by
// the metric behind an above/below criterion: a midpoint whose (median) value lies outside
// the values at its bracket's ends.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "runner/study.h"

namespace cyclo {

enum class BoundaryOutcome { searching, found, none_in_range, not_monotone, failed };
const char* outcome_name(BoundaryOutcome o);  // "found", "none_in_range", ...

// Whether the criterion holds for a value of its metric (an undefined value: it does not).
bool criterion_holds(const BoundarySpec& spec, std::optional<double> value);
// Whether the criterion holds for the majority of the members' values (their number odd).
bool majority_holds(const BoundarySpec& spec, const std::vector<std::optional<double>>& members);

class BoundarySearch {
 public:
  explicit BoundarySearch(const BoundarySpec& spec) : spec_(spec) {}

  // The key's values to evaluate next, in the order of their evaluation indices (both ends
  // at first, then one midpoint); empty when the search is finished.
  std::vector<double> next() const;
  // The result of the next evaluation (the first value of next()): its metric's value for
  // each of the spec's members, in the order of solver.perturbation.
  void record(const std::vector<std::optional<double>>& members);
  // The next evaluation could not be made (a failed job): the search ends.
  void fail(const std::string& reason);

  bool finished() const { return outcome_ != BoundaryOutcome::searching; }
  BoundaryOutcome outcome() const { return outcome_; }
  int evaluations() const { return evaluations_; }
  // The bracket: [low, high] with the criterion's value at each end (nullopt before the
  // end is evaluated).
  double low() const { return low_; }
  double high() const { return high_; }
  std::optional<bool> holds_low() const { return holds_low_; }
  std::optional<bool> holds_high() const { return holds_high_; }
  const std::string& note() const { return note_; }  // why not monotone, or failed

 private:
  double midpoint() const;

  BoundarySpec spec_;
  int evaluations_ = 0;
  double low_ = spec_.low, high_ = spec_.high;
  std::optional<bool> holds_low_, holds_high_;
  std::optional<double> value_low_, value_high_;
  bool monotone_ = true;
  BoundaryOutcome outcome_ = BoundaryOutcome::searching;
  std::string note_;
};

}  // namespace cyclo
