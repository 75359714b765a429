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
#include "runner/equivalence.h"

namespace cyclo {

struct Tolerance {
  double rtol = 0.0, atol = 0.0;
  std::optional<double> margin;  // repro --statistical: the equivalence margin of the means
};
struct Tolerances {
  Tolerance all;                            // --rtol/--atol
  std::map<std::string, Tolerance> metric;  // --tolerances FILE, per metric
  const Tolerance& of(const std::string& name) const;
};
// Reads a YAML map METRIC: {rtol: X, atol: Y, margin: M}; InputError on bad input.
Tolerances load_tolerances(const std::string& path, Tolerance all);

struct Difference {
  std::string job;
  long long index = 0;
  std::string quantity;  // a metric name, or status, series_fingerprint, case, missing
  std::string stored, now;
  std::optional<double> relative;  // |now - stored| / |stored| for numbers
};

// What a comparison left out, and why (a metric stored under another definition, a
// fingerprint of another method).
struct Skipped {
  std::string quantity;
  std::string why;
  long long jobs = 0;
};

struct Comparison {
  std::vector<Difference> differences;
  std::vector<Skipped> skipped;
};

// Metrics that are counts or flags compare exactly whatever the tolerance.
bool is_exact_metric(const std::string& name);

// Every difference of `now` from `stored` over the jobs of `stored`. A metric whose
// definition versions differ, and a fingerprint of another method, are not compared:
// they are listed as skipped.
Comparison compare(const Outcomes& stored, const Outcomes& now, const Tolerances& tol);

// K jobs picked reproducibly for a seed (all of them when K >= their number).
Outcomes sample(const Outcomes& all, long long k, unsigned long long seed);
// Runs the jobs again from their stored cases on `threads` threads (the executor of
// `run`, without claims: nothing is written anywhere).
Outcomes rerun(const Outcomes& jobs, int threads);

// The golden file: CSV text, one row per job and quantity, so a change shows in a diff;
// for a study with members also rows "ensemble,POINT,QUANTITY,VALUE" per design point (its
// first member's job id, and each metric's member count, mean and standard deviation).
std::string golden_text(const Outcomes& jobs, const std::string& study_file,
                        const std::vector<PointStatistics>& points = {});
Outcomes parse_golden(const std::string& text, const std::string& path, std::string* study_file,
                      std::vector<PointStatistics>* points = nullptr);

// The report: a table of differences, what was skipped, and a one-line verdict.
std::string report(const Comparison& c, size_t jobs, const Tolerances& tol);

}  // namespace cyclo
