# Finding 11 (paper Table 3): the sleeves' inertia, 1.101e-5 kg m^2, exceeds m r^2 =
# 1.73e-6 kg m^2 of a 48 g sleeve of 6 mm radius (a thin ring, the largest a sleeve of that
# mass and radius can have); a solid cylinder has m r^2 / 2 = 8.6e-7. Friction spins the
# sleeves; the loss the paper attributes to damping is mostly this. Efficiency against the
# inertia of both external and internal sleeves: Table 3's value, 3.5e-6, m r^2, m r^2/2.
#
# Ensemble size, fixed before the run: the efficiency's members' scatter is 1e-6..4e-6
# (pilot, 3 members); a change of 1e-4 (0.01% of efficiency) is d > 25: n = 2 per arm for a
# two-sided Welch test at alpha 0.05 and power 0.8; 3 members give a CI. 4 x 3 = 12 jobs
# of 0.5 s.
study: sleeve_inertia
description: Efficiency against the sleeves' inertia, Table 3's 1.101e-5 down to a solid cylinder's 8.6e-7 (Table 3), 3 members
case: ../cases/paper.yaml
sweep:
  - zip:
      bodies.sleeve_ext.inertia: [1.101e-5, 3.5e-6, 1.73e-6, 8.6e-7]
      bodies.sleeve_int.inertia: [1.101e-5, 3.5e-6, 1.73e-6, 8.6e-7]
ensemble: {members: 3}
