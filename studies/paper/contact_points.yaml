# Finding 8 (paper section 7): "peak-to-peak values of the torque at the output shaft are
# similar in all models". Observed in single runs: similar with contact.points: all (every
# penetrating point of the profile acts), not with deepest (the one deepest point per
# sleeve: its jumps from point to point make the ripple). The uniform (fd, C = 300) and
# parametric (circle3, C = 200) models x points {deepest, all}, and the exact contact.
#
# Ensemble size, fixed before the run: "similar" must be tested against a difference that
# matters, here 0.1 N m of torque_out_p2p (10% of the ripple); with the members' scatter of
# 0.05 N m (pilot, 3 members) d = 2: n = 6 per arm for a two-sided Welch test at alpha 0.05
# and power 0.8 (simulated power 0.88). 5 x 6 = 30 jobs of 0.5 s.
study: contact_points
description: Output torque ripple with contact.points deepest vs all, uniform/parametric/exact (section 7), 6 members
case: ../cases/paper.yaml
sweep:
  - grid:
      profile.discretization: [arc_length]
      profile.curvature: [fd]
      contact.damping: [300]
      contact.points: [deepest, all]
  - grid:
      profile.discretization: [parametric]
      profile.curvature: [circle3]
      contact.damping: [200]
      contact.points: [deepest, all]
  - grid:
      contact.search: [exact]
ensemble: {members: 6}
