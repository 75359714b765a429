// Drift control at a long horizon (MODEL.md §10, issue 15): 100 s of the paper case (10^7
// steps) with the recommended solver.drift_control: projection must keep
// constraint_violation_max at or below 1e-9; the plain run, for comparison, over 10 s
// (its residual grows about linearly). A benchmark, not a test: the 100 s run takes 2-7
// minutes, too long for every CI run. Exit 1 when the target is missed.
//   bench_drift [T_END]   (default 100)
#include <cstdio>
#include <cstdlib>

#include "engine/simulate.h"

int main(int argc, char** argv) {
  using namespace cyclo;
  const double t_end = argc > 1 ? std::atof(argv[1]) : 100.0;
  Case c;
  c.solver.t_end = t_end;
  c.solver.drift_control = DriftControl::projection;
  const SimulationResult r = simulate(*build_model(c));
  const double v = r.metric("constraint_violation_max").value_or(-1);
  std::printf("%g s with projection: %s, constraint_violation_max %.3g (target <= 1e-9), "
              "converged %g, %.1f s wall\n",
              t_end, r.termination == Termination::completed ? "completed" : "did not complete",
              v, r.metric("converged").value_or(-1), r.wall_time);
  Case plain;
  plain.solver.t_end = t_end / 10;
  const SimulationResult p = simulate(*build_model(plain));
  std::printf("%g s plain: constraint_violation_max %.3g, %.1f s wall\n", plain.solver.t_end,
              p.metric("constraint_violation_max").value_or(-1), p.wall_time);
  return r.termination == Termination::completed && v >= 0 && v <= 1e-9 ? 0 : 1;
}
