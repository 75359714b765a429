# Fig. 11 as a boundary: the smallest derivative increment h at which the fd curvature
# (eqs. 4-7) still lets the paper's model converge, in double and in single precision
# (Fortran REAL), by bisection in log h to 10% (at most 10 runs per precision, where a grid
# of that resolution over [1e-7, 0.1] takes 150). Runs of 0.5 s, as h_sensitivity's.
# The range starts at 1e-7, not 1e-8: since eqs. 4-7 take t +- h in float too (issue 15),
# single precision converges again at h = 1e-8 (below float's resolution of t: t +- h
# rounds to t) while it diverges at every h from 1e-7 to 1e-4, so [1e-8, 0.1] has the same
# outcome at both ends and bisection finds nothing.
study: h_boundary
description: Smallest convergent fd increment h, double and single precision (paper Fig. 11)
case: ../cases/paper.yaml
set: {solver.t_end: 0.5}
sweep:
  - grid:
      profile.fd_precision: [double, single]
  - boundary:
      key: profile.fd_step
      range: [1.0e-7, 0.1]
      scale: log
      criterion: converged
      tol: 0.1
