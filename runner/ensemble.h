// A study's jobs grouped by design point (the values of its swept keys other than
// solver.perturbation, MODEL.md §10): the members' metric values, read from its view
// v_<study>. What cyclo compare and repro --statistical test; a study without members has
// one member per design point.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "db/statistics.h"

namespace cyclo {

class ResultsDb;

// A swept value as the view holds it: a number, or a text (an enum's name).
struct PointValue {
  bool number = false;
  double x = 0;
  std::string text;  // as SQLite prints it
  bool operator==(const PointValue& o) const { return text == o.text; }
  bool operator<(const PointValue& o) const {
    return number && o.number ? x < o.x : number != o.number ? number : text < o.text;
  }
};

struct DesignPoint {
  std::vector<PointValue> values;  // of EnsembleTable::keys
  std::string first_job;           // the job id of its first member
  long long members = 0, done = 0, diverged = 0;
  // Each metric's values of the members that have one (NULLs, e.g. of diverged members,
  // are left out and counted by members - size()).
  std::map<std::string, std::vector<double>> metrics;
};

struct EnsembleTable {
  std::string study;
  std::vector<std::string> keys;     // the design point's swept keys, in the study's order
  std::vector<std::string> metrics;  // the view's metric columns, in its order
  std::vector<DesignPoint> points;   // in the order of their first job
};

// The study's jobs by design point; sql::Error for a missing study.
EnsembleTable read_ensembles(ResultsDb& db, const std::string& study);

// "key=value, key=value" of a design point.
std::string describe_point(const EnsembleTable& t, const DesignPoint& p);

}  // namespace cyclo
