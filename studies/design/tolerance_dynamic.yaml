# A tolerance Monte Carlo: the transmission error of the paper's gearbox (22 N m, 500 rpm,
# exact contact) with manufacturing errors drawn for three tolerance classes, T = 2, 5 and
# 10 um (normal, sigma T/3, cut at 3 sigma): every sleeve's radius and radial and tangential
# position within +-T, both cams' eccentricity within +-T/2, wheel 2's cam phase within an
# arc of +-T on the cam (T / e). The profile has dq = 15 um of backlash and the holes 10 um
# of clearance, so that most draws assemble. Its static twin, tolerance_static.yaml, draws the
# same errors (same blocks, same seeds) for the lost motion.
study: design_tolerance_dynamic
description: Tolerance Monte Carlo, transmission error (dynamic, 22 N m, 500 rpm)
case: ../cases/paper.yaml
set: {contact.search: exact, gearbox.backlash.equidistant: 1.5e-5, gearbox.output.hole_clearance: 1.0e-5}
sweep:
  - list: [{gearbox.errors.phase: 0.0}]     # the nominal gearbox, class 0
  - tolerance:
      samples: 20
      seed: 2
      distribution: normal
      vary: {gearbox.errors.sleeve_radius: 2.0e-6, gearbox.errors.sleeve_radial: 2.0e-6,
             gearbox.errors.sleeve_tangential: 2.0e-6, gearbox.errors.eccentricity: 1.0e-6,
             gearbox.errors.phase: 7.142857e-4}
  - tolerance:
      samples: 20
      seed: 5
      distribution: normal
      vary: {gearbox.errors.sleeve_radius: 5.0e-6, gearbox.errors.sleeve_radial: 5.0e-6,
             gearbox.errors.sleeve_tangential: 5.0e-6, gearbox.errors.eccentricity: 2.5e-6,
             gearbox.errors.phase: 1.785714e-3}
  - tolerance:
      samples: 20
      seed: 10
      distribution: normal
      vary: {gearbox.errors.sleeve_radius: 1.0e-5, gearbox.errors.sleeve_radial: 1.0e-5,
             gearbox.errors.sleeve_tangential: 1.0e-5, gearbox.errors.eccentricity: 5.0e-6,
             gearbox.errors.phase: 3.571429e-3}
timeseries: {every: 10, channels: [te, torque_out, cam_force_w1, cam_force_w2]}
