// The metric table (engine/metrics.h) is the one list of metrics: names, units, meanings
// and how each is computed; the README's table and the result order come from it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "engine/metrics.h"
#include "engine/simulate.h"

namespace cyclo {
namespace {

std::string trim(std::string s) {
  while (!s.empty() && s.back() == ' ') s.pop_back();
  while (!s.empty() && s.front() == ' ') s.erase(s.begin());
  return s;
}

// The rows `| \`name\` | unit | meaning |` of the README's metric table.
std::vector<std::vector<std::string>> readme_metric_rows() {
  std::ifstream in(CYCLO_SOURCE_DIR "/README.md");
  std::vector<std::vector<std::string>> rows;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "| metric | unit | meaning |") inside = true;
    if (!inside) continue;
    if (!line.starts_with("| `")) {
      if (!rows.empty()) break;
      continue;
    }
    // Split on '|' not escaped as "\|".
    std::vector<std::string> cells;
    std::string cell;
    for (size_t i = 1; i < line.size(); ++i) {
      if (line[i] == '\\' && i + 1 < line.size() && line[i + 1] == '|') {
        cell += '|', ++i;
      } else if (line[i] == '|') {
        cells.push_back(trim(cell)), cell.clear();
      } else {
        cell += line[i];
      }
    }
    rows.push_back(cells);
  }
  return rows;
}

TEST(Metrics, TheReadmeTableIsTheMetricTable) {
  const auto rows = readme_metric_rows();
  const auto table = metric_table();
  ASSERT_EQ(rows.size(), table.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 3u) << i;
    EXPECT_EQ(rows[i][0], "`" + std::string(table[i].name) + "`");
    EXPECT_EQ(rows[i][1], table[i].unit) << table[i].name;
    EXPECT_EQ(rows[i][2], table[i].meaning) << table[i].name;
  }
}

TEST(Metrics, NamesAreUniqueSqlColumnsInTableOrder) {
  std::set<std::string> seen;
  const auto names = metric_names();
  ASSERT_EQ(names.size(), metric_table().size());
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(names[i], metric_table()[i].name);
    EXPECT_TRUE(seen.insert(std::string(names[i])).second) << names[i];
    for (char ch : names[i]) EXPECT_TRUE((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_');
    EXPECT_GE(metric_table()[i].version, 1);
    EXPECT_FALSE(metric_table()[i].label.empty());
  }
  // A retired definition is an older version of a metric that exists.
  for (const MetricDefinition& d : retired_metric_definitions()) {
    bool newer = false;
    for (const MetricDefinition& m : metric_table()) newer |= m.name == d.name && m.version > d.version;
    EXPECT_TRUE(newer) << d.name;
  }
}

TEST(Metrics, StatisticIsTheWeightedMeanAndPopulationSpread) {
  // Weights 1, 2, 1 on 1, 2, 4: mean 9/4, variance (1.5625 + 2 * 0.0625 + 3.0625) / 4.
  Statistic s;
  s.add(1, 1), s.add(2, 2), s.add(1, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.25);
  EXPECT_DOUBLE_EQ(s.std(), std::sqrt(4.75 / 4));
  EXPECT_DOUBLE_EQ(s.rms(), std::sqrt((1 + 8 + 16) / 4.0));
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 4);
}

TEST(Metrics, UndefinedWithoutAWindow) {
  MetricInputs in;  // no step in the window
  for (const MetricDefinition& d : metric_table()) {
    const bool always = d.name == "converged" || d.name == "convergence_time" ||
                        d.name == "constraint_violation_max" || d.name == "steps" ||
                        d.name == "rejected_steps";
    EXPECT_EQ(d.value(in).has_value(), always) << d.name;
  }
}

}  // namespace
}  // namespace cyclo
