# Finding 3 (paper Figs. 14-17): "the uniform model is less energetically stable";
# non-convergent from about 0.45 s, both models by about 0.65 s. Suspected (MODEL.md §10):
# the Fortran's float (REAL) state with the driver enforced at acceleration level. The
# divergence-time distribution to 1 s for state double/single x uniform/parametric x
# drift control none/projection (8 design points). Metrics over 0.25-0.5 s (before any
# divergence, so that every arm has them); convergence_time is the time of divergence.
#
# Ensemble size, fixed before the run from a pilot of this design at 3 members (24 jobs):
# the float-state runs without drift control diverged at 0.7724-0.7737 s (uniform) and
# 0.7743-0.7752 s (parametric), scatter s = 7e-4 s; every other arm ran to 1 s. The effect
# the paper states, uniform diverging 0.2 s before parametric, is d ~ 300: n = 2 per arm
# for a two-sided Welch test at alpha 0.05 and power 0.8; even a 10 ms difference (d = 14)
# needs 2. 5 members are taken so that each arm's distribution has quartiles (the
# s_divergence view's convergence_time_q1/_median/_q3), not for power. (The observed
# 1 ms difference, d ~ 1.4, would need 10: it is not what the finding claims.)
# 8 x 5 = 40 jobs of 1 s (members 0-2 are the pilot's jobs).
study: divergence
description: Divergence time to 1 s, float/double state x uniform/parametric x drift control (Figs. 14-17), 5 members
case: ../cases/paper.yaml
set: {solver.t_end: 1.0}
sweep:
  - grid:
      profile.discretization: [arc_length]
      profile.curvature: [fd]
      contact.damping: [300]
      solver.state_precision: [double, single]
      solver.drift_control: [none, projection]
  - grid:
      profile.discretization: [parametric]
      profile.curvature: [circle3]
      contact.damping: [200]
      solver.state_precision: [double, single]
      solver.drift_control: [none, projection]
ensemble: {members: 5}
timeseries: {every: 20, channels: [torque_out, energy_kinetic, energy_elastic, penetration_ext_max, force_ext_max]}
