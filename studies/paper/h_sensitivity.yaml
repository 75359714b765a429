# Paper Figs. 11 and 20: the derivative increment h of eqs. 4-7, from 1e-4 to 1, in double
# precision and in single precision (Fortran's default REAL). MODEL.md §3: in double
# precision small h is accurate; the paper's "small h is unstable" needs single precision.
study: h_sensitivity
description: Derivative increment h in double and single precision (paper Figs. 11, 20)
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.fd_precision: [double, single]
      profile.fd_step: {logspace: [1.0e-4, 1.0, 5]}
timeseries: {every: 5, channels: [torque_out, force_ext_01, fn_w1_01, stiffness_w1_01]}
