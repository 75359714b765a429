# Finding 4 (paper Figs. 16-17): the largest dissipated energy per contact in 0-0.1 s,
# 0.94 mJ (uniform, C = 300) and 0.559 mJ (parametric, C = 200); the paper's eq. 21 is the
# full C v_n^2, and its ratio 1.68 is close to the dampings' 300/200 = 1.5. The damping-only
# energy (energy_damping_peak, eq. 21 with the law's coefficient) with the IMPACT ramp
# (d_max = 1e-4 m: a fraction of C acts at micrometre penetrations) and with all of C
# (d_max = 1e-9 m), and, to separate C from the discretization, the uniform model at the
# parametric model's C = 200. Window 0-0.1 s, as the paper reads it.
#
# Ensemble size, fixed before the run: the effects are factors (the paper's number against
# cyclo's, 1.68 against the ratio of two models); the members' scatter of
# energy_damping_peak in the pilot (3 members, window 0.25-0.5 s) is 0.1-0.3% of its mean,
# so a 10% difference is d > 30: n = 2 per arm for a two-sided Welch test at alpha 0.05 and
# power 0.8 (the start-up window may scatter more: 3 members give a CI with 2 degrees of
# freedom). 6 x 3 = 18 jobs of 0.1 s.
study: damping_energy
description: Damping-only energy per contact in 0-0.1 s, IMPACT ramp vs all of C (Figs. 16-17), 3 members
case: ../cases/paper.yaml
set: {solver.t_end: 0.1, metrics.window: [0.0, 0.1]}
sweep:
  - grid:
      profile.discretization: [arc_length]
      profile.curvature: [fd]
      contact.damping: [300, 200]
      contact.damping_depth: [1.0e-4, 1.0e-9]
  - grid:
      profile.discretization: [parametric]
      profile.curvature: [circle3]
      contact.damping: [200]
      contact.damping_depth: [1.0e-4, 1.0e-9]
ensemble: {members: 3}
timeseries:
  every: 5
  channels: [power_damping, vn_w1_01, damping_w1_01, damping_w1_02, damping_w1_03, damping_w1_04, damping_w1_05, damping_w1_06, damping_w1_07, damping_w1_08,
    damping_w1_09, damping_w1_10, damping_w1_11, damping_w1_12, damping_w1_13, damping_w1_14, damping_w1_15, damping_w1_16]
