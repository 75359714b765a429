// cyclo profile CASE [--set K=V]... [-o FILE.csv]: the discretized wheel profile.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fmt/format.h>

#include "engine/profile.h"
#include "runner/case_file.h"
#include "runner/commands.h"
#include "runner/output_file.h"

namespace cyclo {

namespace {

struct ProfileArgs {
  std::string case_path;
  std::vector<std::string> sets;
  std::string out;
};

int run_profile(const ProfileArgs& a) {
  const Case c = load_case(a.case_path, a.sets);
  const WheelProfile p = build_profile(c.gearbox, c.profile, c.stiffness.r_max);

  fmt::memory_buffer csv;
  fmt::format_to(std::back_inserter(csv), "i,t,x,y,s,R,R_exact\n");
  for (int i = 0; i < p.size(); ++i)
    fmt::format_to(std::back_inserter(csv), "{},{},{},{},{},{},{}\n", i, p.t[i], p.x[i], p.y[i],
                   p.s[i], p.R[i], p.R_exact[i]);
  write_output(a.out, std::string_view(csv.data(), csv.size()));

  const ProfileSummary s = summarize(p);
  const double mean = s.length / s.points;
  spdlog::info(
      "profile: {} points ({}, curvature {}), length {:.6f} m; spacing {:.4g}..{:.4g} m "
      "({:+.2f}% / {:+.2f}% of L/N); concave {:.1f}% of points; {} points with |R| bounded "
      "to {} m; {} points with the wrong sign (R concave where R_exact is convex, or back)",
      s.points, enum_name(c.profile.discretization), enum_name(c.profile.curvature), s.length,
      s.spacing_min, s.spacing_max, 100 * (s.spacing_min / mean - 1),
      100 * (s.spacing_max / mean - 1), 100 * s.concave_share, s.bounded_points,
      c.stiffness.r_max, s.wrong_sign);
  return 0;
}

}  // namespace

void setup_profile(CLI::App& sub, Action& action) {
  auto a = std::make_shared<ProfileArgs>();
  sub.add_option("case", a->case_path, "Case file (YAML), e.g. studies/cases/paper.yaml")
      ->required();
  sub.add_option("--set", a->sets, "Override a case value: KEY=VALUE (dotted key, YAML value)")
      ->type_name("KEY=VALUE");
  sub.add_option("-o,--output", a->out, "Write the CSV here instead of standard output");
  sub.footer(
      "Columns: i, t [rad], x [m], y [m] (wheel frame), s [m] (arc length from t = 0),\n"
      "R [m] (signed curvature radius by the case's method, |R| <= stiffness.r_max,\n"
      "negative = concave), R_exact [m] (analytic, unbounded). Summary on stderr.");
  sub.callback([&action, a] { action = [a] { return run_profile(*a); }; });
}

}  // namespace cyclo
