# The stability boundary of the time step (paper section 6: RK2 at dt = 1e-5 s, and the
# damping that convergence needs): for each contact damping C and stiffness model, the
# largest dt at which the paper's model still converges, found by bisection in log dt to
# 5% (9 runs per design point, where a grid of the same resolution over [3e-6, 1e-4] s
# takes 73). Runs of 0.3 s: past the drive's ramp (0.2 s), where the speed is full.
study: dt_boundary
description: Largest convergent time step against contact damping, Hertz and constant stiffness
case: ../cases/paper.yaml
set: {solver.t_end: 0.3, metrics.window: [0.2, 0.3]}
sweep:
  - grid:
      stiffness.model: [hertz, constant]
      contact.damping: [30, 100, 300, 1000, 3000, 10000]
  - boundary:
      key: solver.dt
      range: [3.0e-6, 1.0e-4]
      scale: log
      criterion: converged
      tol: 0.05
