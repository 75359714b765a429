# Finding 9 (paper Figs. 3-10, 21-24): external and internal penetration, contact
# stiffness, external and internal sleeve force, relative (normal) velocity at the external
# and internal sleeves, uniform (fd, C = 300) against parametric (circle3, C = 200); beside
# them the exact contact and the uniform model with MSC Adams' constant stiffness
# (3.16e7 N/m^1.5, Table 2), the run comparable with the paper's Adams curves. Wheel 1 at
# external sleeve 01 and internal sleeve 1; series at every 2nd step for member 0's figures.
#
# Ensemble size, fixed before the run: the numbers the README gives are peaks (penetration,
# stiffness, force) whose members' scatter in the pilot (3 members) is 0.02-0.07 N of
# ~111 N for force_ext_peak and 0.1-0.2 N for force_int_peak; the model differences to
# resolve are several N (uniform against parametric) to factors (Hertz against constant
# stiffness), d > 10: n = 2 per arm for a two-sided Welch test at alpha 0.05 and power 0.8;
# 3 members give a CI. 4 x 3 = 12 jobs of 0.5 s.
study: sleeve_contact
description: Penetration, stiffness, sleeve forces and relative velocity, uniform/parametric/exact/constant stiffness (Figs. 3-10, 21-24), 3 members
case: ../cases/paper.yaml
sweep:
  - list:
      - {profile.discretization: arc_length, profile.curvature: fd, contact.damping: 300}
      - {profile.discretization: parametric, profile.curvature: circle3, contact.damping: 200}
      - {contact.search: exact}
      - {stiffness.model: constant}
ensemble: {members: 3}
timeseries: {every: 2, channels: [penetration_w1_01, penetration_w1_i1, stiffness_w1_01, stiffness_w1_i1, force_ext_01, force_int_1, vn_w1_01, vn_w1_i1, fn_w1_01, fn_w1_i1]}
