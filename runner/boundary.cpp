#include "runner/boundary.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "runner/case_file.h"

namespace cyclo {

const char* outcome_name(BoundaryOutcome o) {
  switch (o) {
    case BoundaryOutcome::searching:
      return "searching";
    case BoundaryOutcome::found:
      return "found";
    case BoundaryOutcome::none_in_range:
      return "none_in_range";
    case BoundaryOutcome::not_monotone:
      return "not_monotone";
    case BoundaryOutcome::failed:
      return "failed";
  }
  return "";
}

bool criterion_holds(const BoundarySpec& spec, std::optional<double> value) {
  if (!value) return false;
  switch (spec.test) {
    case BoundarySpec::Test::is_one:
      return *value == 1.0;
    case BoundarySpec::Test::above:
      return *value > spec.threshold;
    case BoundarySpec::Test::below:
      return *value < spec.threshold;
  }
  return false;
}

bool majority_holds(const BoundarySpec& spec, const std::vector<std::optional<double>>& members) {
  const auto n = std::count_if(members.begin(), members.end(),
                               [&](std::optional<double> v) { return criterion_holds(spec, v); });
  return 2 * static_cast<size_t>(n) > members.size();
}

namespace {

// The members' median (the value of a single member), undefined when a member's is: the
// value the monotonicity check compares.
std::optional<double> median(std::vector<std::optional<double>> members) {
  if (std::any_of(members.begin(), members.end(), [](auto v) { return !v; })) return std::nullopt;
  std::sort(members.begin(), members.end());
  return members[members.size() / 2];
}

}  // namespace

double BoundarySearch::midpoint() const {
  // The geometric mean as sqrt(a) sqrt(b): no underflow of a b, and IEEE-754 basic
  // operations only (the same bits everywhere).
  return spec_.log ? std::sqrt(low_) * std::sqrt(high_) : low_ + 0.5 * (high_ - low_);
}

std::vector<double> BoundarySearch::next() const {
  if (finished()) return {};
  if (evaluations_ == 0) return {spec_.low, spec_.high};
  if (evaluations_ == 1) return {spec_.high};
  return {midpoint()};
}

void BoundarySearch::record(const std::vector<std::optional<double>>& members) {
  const double x = next().at(0);
  const bool holds = majority_holds(spec_, members);
  const std::optional<double> value = median(members);
  ++evaluations_;
  if (evaluations_ == 1) {
    holds_low_ = holds, value_low_ = value;
    return;
  }
  if (evaluations_ == 2) {
    holds_high_ = holds, value_high_ = value;
    if (*holds_low_ == *holds_high_)
      outcome_ = BoundaryOutcome::none_in_range;
    else if (spec_.bisections() == 0)
      outcome_ = BoundaryOutcome::found;
    return;
  }
  // A monotone metric takes at a midpoint a value between those at its bracket's ends.
  if (spec_.test != BoundarySpec::Test::is_one && value && value_low_ && value_high_ &&
      (*value < std::min(*value_low_, *value_high_) ||
       *value > std::max(*value_low_, *value_high_)) &&
      monotone_) {
    monotone_ = false;
    const std::string key = case_keys()[static_cast<size_t>(spec_.key)];
    note_ = fmt::format(
        "evaluation {} at {} = {}: {} = {} lies outside [{}, {}], its values at "
        "the bracket's ends: {} is not monotone in {} there",
        evaluations_ - 1, key, x, spec_.metric, *value, std::min(*value_low_, *value_high_),
        std::max(*value_low_, *value_high_), spec_.metric, key);
  }
  if (holds == *holds_low_)
    low_ = x, value_low_ = value;
  else
    high_ = x, value_high_ = value;
  if (evaluations_ == spec_.max_evaluations())
    outcome_ = monotone_ ? BoundaryOutcome::found : BoundaryOutcome::not_monotone;
}

void BoundarySearch::fail(const std::string& reason) {
  outcome_ = BoundaryOutcome::failed;
  note_ = reason;
}

}  // namespace cyclo
