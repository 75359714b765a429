# Number of profile points N (paper section 1 and [13]): how torque ripple and convergence
# depend on the density of the discretization, for each discretization method (exact
# curvature), and for the paper's parametric model (circle3), which the paper finds
# non-convergent for dense discretization (section 8): its N goes further.
study: n_sensitivity
description: Profile points N for parametric, arc-length and adaptive discretization
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.discretization: [parametric, arc_length, adaptive]
      profile.curvature: [analytic]
      profile.points: [500, 1000, 2000, 4000, 8000, 16000]
  - grid:
      profile.discretization: [parametric]
      profile.curvature: [circle3]
      contact.damping: [200]
      profile.points: [500, 1000, 2000, 4000, 8000, 16000, 32000, 64000]
timeseries: {every: 20, channels: [torque_out, torque_in]}
