# Findings 1 and 6 (paper Figs. 11 and 20): the derivative increment h of eqs. 4-7 in double
# and single precision. Finding 1: small h makes the derivative unstable (expected: only in
# float). Finding 6: the output torque is a random signal for every h, of similar amplitude:
# which h differences in the ripple are beyond the members' scatter?
#
# Ensemble size, fixed before the run (pilot: studies/paper/divergence.yaml's design at 3
# members, the paper's uniform model in double state: torque_out_p2p scattered by
# s = 0.052 and 0.016 N m, torque_out_std by 4e-4 N m, force_ext_peak by 0.07 N):
# finding 6 must resolve a ripple difference of 10% of the ripple (0.09 N m) in
# torque_out_p2p; with s = 0.05 N m that is d = Delta/s ~ 2, and a two-sided Welch test at
# alpha 0.05 with power 0.8 needs n = 6 per arm (simulated power of the t test, 0.88 at 6,
# below 0.8 at 5). Finding 1's effect (divergence at 0.04 s against a 0.5 s run, scatter
# ~1 ms) needs 2. So 6 members: 10 design points x 6 = 60 jobs of 0.5 s.
study: h_sensitivity
description: Derivative increment h in double and single precision (paper Figs. 11, 20), 6 members
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.fd_precision: [double, single]
      profile.fd_step: {logspace: [1.0e-4, 1.0, 5]}
ensemble: {members: 6}
timeseries: {every: 5, channels: [torque_out, force_ext_01, fn_w1_01, stiffness_w1_01]}
