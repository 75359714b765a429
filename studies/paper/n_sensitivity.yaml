# Finding 10 (the paper's future work): every discretization with exact curvature
# (profile.curvature: analytic, so that only the points differ: fd at a fixed h converges
# to another model) against N, converging to the exact contact (contact.search: exact, the
# continuous profile) as N grows. Stated tolerance, fixed before the run: a discretization
# has converged at N when its mean ripple (torque_out_std) is within 0.01 N m of the exact
# contact's and its mean peak external force (force_ext_peak) within 1% of it.
#
# Ensemble size, fixed before the run: the tolerance must be resolved against the members'
# scatter: torque_out_std scatters by 3e-4..4e-4 N m, force_ext_peak by 0.02-0.07 N (pilot,
# 3 members, N = 4000), so 0.01 N m and 1% (1.1 N) are d > 15: n = 2 per arm for a
# two-sided Welch test at alpha 0.05 and power 0.8; 3 members give a CI.
# (3 discretizations x 6 N + exact) x 3 = 57 jobs of 0.5 s.
study: n_sensitivity
description: Profile points N for parametric, arc-length and adaptive discretization (exact curvature) vs the exact contact, 3 members
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.discretization: [parametric, arc_length, adaptive]
      profile.curvature: [analytic]
      profile.points: [1000, 2000, 4000, 8000, 16000, 32000]
  - grid:
      contact.search: [exact]
ensemble: {members: 3}
timeseries: {every: 20, channels: [torque_out, torque_in]}
