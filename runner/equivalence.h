// repro --statistical (MODEL.md §9, §10): builds that cannot agree in bits (another
// compiler or architecture) are compared by the statistics of their ensembles. The golden
// file keeps, per design point, each metric's member count, mean and standard deviation;
// a fresh run is equivalent when for every metric the 90% Welch confidence interval of the
// difference of the means lies within +-margin (two one-sided tests at alpha = 0.05).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "db/statistics.h"
#include "runner/ensemble.h"

namespace cyclo {

struct Tolerances;

struct PointStatistics {
  std::string first_job;  // the id of its first member: the same design point in every build
  long long members = 0;
  std::map<std::string, stats::Summary> metrics;  // n, mean, std (NaN when undefined)
};

std::vector<PointStatistics> point_statistics(const EnsembleTable& t);

// One "ensemble,POINT,QUANTITY,VALUE" row of a golden file into `points`; false when it is
// not one.
bool read_point_statistics(const std::string& point, const std::string& quantity,
                           const std::string& value, std::vector<PointStatistics>& points);

// The margin of a metric without one in the tolerances file: 5 standard deviations of the
// golden members plus 1e-9 of the mean (so that a metric without spread, a count or a
// flag, must agree to 1e-9). With M = 3 members the 90% interval of the difference of two
// ensembles' means is about +-1.7 standard deviations when they agree, so a margin of 5
// passes builds that agree and fails a shift of the mean by 5 standard deviations or more.
double default_margin(const stats::Summary& golden);
inline constexpr double kDefaultMarginStds = 5.0;

// The equivalence test of `now` against `golden`, as a report; *equivalent says the verdict.
std::string equivalence_report(const std::vector<PointStatistics>& golden,
                               const std::vector<PointStatistics>& now, const Tolerances& tol,
                               bool* equivalent);

}  // namespace cyclo
