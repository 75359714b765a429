# The exact contact (contact.search: exact, MODEL.md §4: the deepest point of the continuous
# profile) against the paper's two discretized models, N = 4000: the output torque at every
# step (a decimated series aliases the point-passing lines) for its spectrum, 1 s after
# the ramp.
study: exact
description: Exact contact against the uniform and parametric discretizations (spectrum)
case: ../cases/paper.yaml
set: {solver.t_end: 1.25, metrics.window: [0.25, 1.25]}
sweep:
  - list:
      - {contact.search: exact}
      - {profile.discretization: arc_length, profile.curvature: fd, contact.damping: 300}
      - {profile.discretization: parametric, profile.curvature: circle3, contact.damping: 200}
timeseries: {every: 1, channels: [torque_out, torque_in, omega_in]}
