# Finding 5 (paper Figs. 18-19): "the contact viscous damping is the source of efficiency
# decrease"; MSC Adams with C = 10 000 N s/m gave a mean input torque of 1.8 N m.
# Suspected: true with Adams' constant stiffness (3.16e7 N/m^1.5: penetrations of ~0.17 mm,
# beyond d_max = 1e-4 m, so all of C acts), not with Hertz steel stiffness (micrometre
# penetrations: ~1% of C acts). Stiffness model {hertz, constant 3.16e7, 1e8, 1e9} x
# C {50, 300, 3000, 10000} at the paper's d_max = 1e-4 m and mu = 0.05.
#
# Validity: dt = 2.5e-6 s with RK2 for every point (C = 10 000 with all of C acting needs
# about that); a point counts only where energy_balance_error < 1% (the v_ and s_ views
# give it per member). Cost: 4x the steps of dt = 1e-5, so the runs are 0.4 s (the ramp ends
# at 0.2 s) with the metrics over 0.25-0.4 s, and C is sampled at 4 values. The first run
# measured energy_balance_error 1.9% for K = 3.16e7 at C = 10 000 (0.9% at C = 3000): those
# two soft stiffnesses at C = 3000 and 10 000 also run at dt = 1.25e-6 s (the third grid;
# RK2's error falls as dt^2), and the README takes the point at the dt where it is valid.
#
# Ensemble size, fixed before the run: the effect to resolve is the efficiency loss due
# to C: the paper's 1.8 N m input torque against 1.5 N m is 17% of it (efficiency 0.82
# against 0.98); even 0.1% of efficiency (1e-3) is d > 200 against the members' scatter of
# 1e-6..4e-6 (pilot, 3 members): n = 2 per arm for a two-sided Welch test at alpha 0.05 and
# power 0.8; 3 members give a CI. 16 x 3 = 48 jobs of 0.4 s at dt = 2.5e-6 and
# 4 x 3 = 12 at dt = 1.25e-6.
study: stiffness_damping
description: Stiffness model x contact damping C, efficiency and input torque at a valid dt (Figs. 18-19), 3 members
case: ../cases/paper.yaml
set: {solver.dt: 2.5e-6, solver.t_end: 0.4, metrics.window: [0.25, 0.4]}
sweep:
  - grid:
      stiffness.model: [hertz]
      contact.damping: [50, 300, 3000, 10000]
      solver.dt: [2.5e-6]
  - grid:
      stiffness.model: [constant]
      stiffness.constant: [31622777, 1.0e8, 1.0e9]
      contact.damping: [50, 300, 3000, 10000]
      solver.dt: [2.5e-6]
  - grid:
      stiffness.model: [constant]
      stiffness.constant: [31622777, 1.0e8]
      contact.damping: [3000, 10000]
      solver.dt: [1.25e-6]
ensemble: {members: 3}
