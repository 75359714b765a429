// contact.search: the window search must give the brute-force search's time series bit for
// bit (same deepest point at every stage), for the deepest point and for all points; the
// exact search must not see the discretized profile at all.
#include <gtest/gtest.h>

#include <vector>

#include "engine/simulate.h"

namespace cyclo {
namespace {

struct Rows : SeriesSink {
  void columns(std::span<const std::string> names) override { width = names.size(); }
  void row(std::span<const double> values) override {
    rows.emplace_back(values.begin(), values.end());
  }
  size_t width = 0;
  std::vector<std::vector<double>> rows;
};

struct Series {
  SimulationResult result;
  Rows rows;
};

Series run(Case c, ContactSearch search, double t_end) {
  c.contact.search = search;
  c.solver.t_end = t_end;
  c.metrics.window = {0.5 * t_end, t_end};
  Series s;
  RunControl control;
  control.every = 10;
  control.sink = &s.rows;
  s.result = simulate(*build_model(c), control);
  return s;
}

void expect_identical(const Case& c, double t_end) {
  const Series window = run(c, ContactSearch::window, t_end);
  const Series brute = run(c, ContactSearch::brute, t_end);
  ASSERT_EQ(window.result.termination, Termination::completed);
  EXPECT_EQ(window.result.series_fingerprint, brute.result.series_fingerprint);
  ASSERT_EQ(window.rows.rows.size(), brute.rows.rows.size());
  for (size_t i = 0; i < window.rows.rows.size(); ++i)
    ASSERT_EQ(window.rows.rows[i], brute.rows.rows[i]) << "row " << i;
  ASSERT_EQ(window.result.metrics.size(), brute.result.metrics.size());
  for (size_t i = 0; i < window.result.metrics.size(); ++i)
    EXPECT_EQ(window.result.metrics[i], brute.result.metrics[i]) << metric_names()[i];
  // The run had contacts to find.
  EXPECT_GT(window.result.metric("force_ext_peak").value_or(0.0), 10.0);
}

TEST(Search, WindowEqualsBruteOnThePaperCase) {
  expect_identical(Case{}, 0.05);
}

TEST(Search, WindowEqualsBruteWithAllPoints) {
  Case c;
  c.contact.points = ContactPoints::all;
  expect_identical(c, 0.01);
}

// search: exact looks at the continuous profile only, through a coarse table of a fixed
// size: the same bits for any profile.points, discretization and curvature method.
TEST(Search, ExactIgnoresTheDiscretization) {
  Case paper;  // arc_length, fd, N = 4000
  Case parametric = paper;
  parametric.profile.discretization = Discretization::parametric;
  parametric.profile.curvature = CurvatureMethod::circle3;
  parametric.profile.points = 1000;
  Case adaptive = paper;
  adaptive.profile.discretization = Discretization::adaptive;
  adaptive.profile.curvature = CurvatureMethod::analytic;
  adaptive.profile.points = 16000;
  const Series exact = run(paper, ContactSearch::exact, 0.05);
  ASSERT_EQ(exact.result.termination, Termination::completed) << exact.result.failure_reason;
  EXPECT_GT(exact.result.metric("force_ext_peak").value_or(0.0), 10.0);
  for (const Case& c : {parametric, adaptive}) {
    SCOPED_TRACE(testing::Message() << enum_name(c.profile.discretization) << " N = "
                                    << c.profile.points);
    const Series other = run(c, ContactSearch::exact, 0.05);
    EXPECT_EQ(other.result.series_fingerprint, exact.result.series_fingerprint);
    ASSERT_EQ(other.rows.rows.size(), exact.rows.rows.size());
    for (size_t i = 0; i < exact.rows.rows.size(); ++i)
      ASSERT_EQ(other.rows.rows[i], exact.rows.rows[i]) << "row " << i;
    for (size_t i = 0; i < exact.result.metrics.size(); ++i)
      EXPECT_EQ(other.result.metrics[i], exact.result.metrics[i]) << metric_names()[i];
  }
  // And it is another contact than the discretized one's.
  EXPECT_NE(run(paper, ContactSearch::window, 0.05).result.series_fingerprint,
            exact.result.series_fingerprint);
}

}  // namespace
}  // namespace cyclo
