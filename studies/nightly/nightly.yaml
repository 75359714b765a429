# The nightly reproducibility reference: short runs that together touch every
# discretization, curvature method, contact law, stiffness model, contact search and
# integrator, the static analysis and the assembly with manufacturing errors.
# Its metrics and series hashes are kept in golden.csv (cyclo repro --golden), and so are
# the statistics of each design point's 3 members (wheel 1 starting 0, 1 and 2 ulps off,
# MODEL.md §10), for builds that cannot agree in bits (cyclo repro --golden --statistical).
# The members triple the cost: 60 jobs, about 30 s on 2 cores instead of 10.
study: nightly
description: Nightly reference set — each discretization, curvature, contact law and integrator
case: ../cases/paper.yaml
set: {solver.t_end: 0.05, metrics.window: [0.025, 0.05], profile.points: 2000}
sweep:
  - list:
      - {profile.discretization: arc_length, profile.curvature: fd}
      - {profile.discretization: arc_length, profile.curvature: fd, profile.fd_precision: single, profile.fd_step: 1.0e-4}
      - {profile.discretization: arc_length, profile.curvature: analytic}
      - {profile.discretization: parametric, profile.curvature: circle3, contact.damping: 200}
      - {profile.discretization: parametric, profile.curvature: fd, profile.fd_step: 0.1}
      - {profile.discretization: adaptive, profile.curvature: analytic}
      - {contact.law: hunt_crossley, contact.hunt_crossley_alpha: 0.5}
      - {contact.law: lankarani_nikravesh}
      - {contact.law: flores}
      - {contact.law: kelvin_voigt, contact.damping: 2000}
      - {stiffness.model: constant}
      - {stiffness.k_max: 2.0e10, stiffness.r_max: 0.05}
      - {contact.points: all}
      - {solver.integrator: rk2_midpoint}
      - {solver.integrator: rk4}
      - {solver.integrator: dopri5, solver.rtol: 1.0e-5, solver.atol: 1.0e-8, solver.dt_max: 2.0e-5}
      - {solver.dt: 2.0e-5, solver.t_end: 0.05}
      - {contact.search: exact}
      - {analysis: static, gearbox.backlash.equidistant: 1.0e-5, static.input_angle: 0.3}
      - {contact.search: exact, gearbox.backlash.equidistant: 5.0e-6, gearbox.output.hole_clearance: 4.0e-6,
         gearbox.errors.sleeve_radius: -1.0e-6, gearbox.errors.sleeve_tangential: 8.0e-6,
         gearbox.errors.eccentricity: 2.0e-6, gearbox.errors.phase: 1.0e-3}
ensemble: {members: 3}
