// Reproducibility checks: the same jobs computed again (or read from another database or
// the golden file) must give the same metrics and the same series hash. By default "the
// same" means the same bits (MODEL.md §9); tolerances are for other architectures or
// compilers, where peaks of this chaotic signal then agree only statistically.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "db/results.h"

namespace cyclo {

// What a job's result is made of, for comparison.
struct JobOutcome {
  long long index = 0;  // in its study, for reports
  std::string status;
  std::string series_sha256;
  std::string case_json;
  std::map<std::string, std::optional<double>> metrics;
};
using Outcomes = std::map<std::string, JobOutcome>;  // by job id

struct Tolerance {
  double rtol = 0.0, atol = 0.0;
};
struct Tolerances {
  Tolerance all;                            // --rtol/--atol
  std::map<std::string, Tolerance> metric;  // --tolerances FILE, per metric
  const Tolerance& of(const std::string& name) const;
};
// Reads a YAML map METRIC: {rtol: X, atol: Y}; InputError on bad input.
Tolerances load_tolerances(const std::string& path, Tolerance all);

struct Difference {
  std::string job;
  long long index = 0;
  std::string quantity;  // a metric name, or status, series_sha256, missing
  std::string stored, now;
  std::optional<double> relative;  // |now - stored| / |stored| for numbers
};

// Metrics that are counts or flags compare exactly whatever the tolerance.
bool is_exact_metric(const std::string& name);

// Every difference of `now` from `stored` over the jobs of `stored`.
std::vector<Difference> compare(const Outcomes& stored, const Outcomes& now, const Tolerances& tol);

// Finished (done or diverged) jobs of a database, of one study or of all.
Outcomes load_outcomes(ResultsDb& db, const std::string& study = "");
// K jobs picked reproducibly for a seed (all of them when K >= their number).
Outcomes sample(const Outcomes& all, long long k, unsigned long long seed);
// Runs the jobs again from their stored cases, on `threads` threads.
Outcomes rerun(const Outcomes& jobs, int threads);

// The golden file: CSV text, one row per job and quantity, so a change shows in a diff.
std::string golden_text(const Outcomes& jobs, const std::string& study_file);
Outcomes parse_golden(const std::string& text, const std::string& path, std::string* study_file);

// The report: a table of differences and a one-line verdict.
std::string report(const std::vector<Difference>& diffs, size_t jobs, const Tolerances& tol);

}  // namespace cyclo
