# Contact damping C (paper Figs. 18-19 and section 7): the source of the efficiency loss
# and a condition of convergence. The uniform model at the paper's d_max = 1e-4 m (Table 2:
# the damping ramps in over the first 0.1 mm of penetration, as MSC Adams IMPACT) and at
# d_max = 1e-6 m, where the whole of C acts at the micrometre penetrations of this gearbox,
# each with and without friction (MODEL.md §4, §6: at d_max = 1e-4 m about 1% of C acts
# and friction makes most of the loss); the parametric model at the paper's settings.
study: damping
description: Contact damping vs efficiency and convergence (paper Figs. 18, 19)
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.discretization: [arc_length]
      profile.curvature: [fd]
      contact.damping_depth: [1.0e-4, 1.0e-6]
      contact.friction.mu: [0.05, 0.0]
      contact.damping: [50, 100, 200, 300, 600, 1000, 3000, 10000]
  - grid:
      profile.discretization: [parametric]
      profile.curvature: [circle3]
      contact.damping_depth: [1.0e-4]
      contact.friction.mu: [0.05]
      contact.damping: [50, 100, 200, 300, 600, 1000, 3000, 10000]
timeseries: {every: 10, channels: [torque_in, torque_out, power_dissipated, energy_dissipated]}
