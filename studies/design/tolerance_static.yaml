# The static twin of tolerance_dynamic.yaml: the same draws of manufacturing errors (the
# same blocks and seeds), each job the equilibrium at 22 N m with the input held at 0, its
# lost motion (between +-3% of 22 N m), rigid dead zone and wind-up.
study: design_tolerance_static
description: Tolerance Monte Carlo, lost motion and wind-up (static, 22 N m)
case: ../cases/paper.yaml
set: {analysis: static, contact.search: exact, gearbox.backlash.equidistant: 1.5e-5, gearbox.output.hole_clearance: 1.0e-5}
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
