# Bounds on curvature radius and stiffness (paper Fig. 12, MODEL.md §4): noisy fd curvature
# near inflection points gives concave |R| near q, so R* and K spike; the bound R_max and
# an optional K_max curb the impulses.
study: stiffness_bounds
description: R_max and K_max against stiffness peaks and torque impulses (paper Figs. 12-13)
case: ../cases/paper.yaml
set: {profile.fd_step: 5.0e-2}
sweep:
  - grid:
      stiffness.r_max: [0.02, 0.1, 1.0, 10.0]
      stiffness.k_max: [null, 5.0e10]
timeseries: {every: 2, channels: [torque_out, stiffness_w1_01, fn_w1_01]}
