# Finding 2 (paper Figs. 12-13): impulses in the uniform model's output torque, "bounded
# because the radius of curvature is limited to 1 m". At the paper's h = 1e-2 the fd
# curvature never reaches the bound, so the mechanism is tested where R may grow: h = 0.05,
# R_max in {0.02, 0.1, 1, 10} m x K_max in {none, 5e10 N/m^1.5}.
#
# Ensemble size, fixed before the run: the effect to resolve is the impulses' excess ripple,
# 1.31 against ~0.85 N m peak to peak in single runs (Delta ~ 0.45 N m); the members'
# scatter of torque_out_p2p in the paper's uniform model (pilot, 3 members) is at most
# 0.05 N m, so d ~ 9 and a two-sided Welch test at alpha 0.05 and power 0.8 needs n = 2;
# 3 members give a confidence interval with 2 degrees of freedom. 8 x 3 = 24 jobs of 0.5 s.
study: stiffness_bounds
description: R_max and K_max against stiffness peaks and torque impulses (paper Figs. 12-13), 3 members
case: ../cases/paper.yaml
set: {profile.fd_step: 5.0e-2}
sweep:
  - grid:
      stiffness.r_max: [0.02, 0.1, 1.0, 10.0]
      stiffness.k_max: [null, 5.0e10]
ensemble: {members: 3}
timeseries: {every: 2, channels: [torque_out, stiffness_w1_01, fn_w1_01]}
