# Finding 7 (paper section 8): "the parametric discretization model is non-convergent for
# dense discretization". Suspected: eqs. 17-19 (the three-point circle) in the Fortran's
# float: profile.circle3_precision double/single x N {4000, 16000, 64000}, the paper's
# parametric model (circle3, C = 200), 0.5 s.
#
# Ensemble size, fixed before the run: the effect is a divergence (convergence_time < 0.5 s)
# or a ripple that grows with N; the members' scatter of torque_out_p2p in the parametric
# model (pilot, 3 members) is 0.02-0.04 N m, so a ripple difference of 0.2 N m is d > 5:
# n = 3 per arm for a two-sided Welch test at alpha 0.05 and power 0.8 (0.99 at 3).
# 6 x 3 = 18 jobs of 0.5 s.
study: circle3_precision
description: Three-point circle in float vs double, parametric model, N up to 64000 (section 8), 3 members
case: ../cases/paper_parametric.yaml
sweep:
  - grid:
      profile.circle3_precision: [double, single]
      profile.points: [4000, 16000, 64000]
ensemble: {members: 3}
timeseries: {every: 20, channels: [torque_out]}
