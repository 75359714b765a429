# The torsional stiffness curve of the paper's gearbox (MODEL.md §11): the static equilibrium
# of the wheels and the output under torques from -22 to +22 N m (input held at 0), with the
# exact contact, for the ideal profile and two equidistant backlashes. Each job's metrics hold
# its wind-up (te_mean), the slope between T/2 and T (torsional_stiffness), the lost motion
# between +-3% of T (lost_motion) and the rigid dead zone (lost_motion_rigid); its one-row
# series holds every contact force at the equilibrium.
study: design_stiffness
description: Torsional stiffness curve, -22 to 22 N m, backlash dq = 0, 10, 20 um (static)
case: ../cases/paper.yaml
set: {analysis: static, contact.search: exact}
sweep:
  - grid:
      gearbox.backlash.equidistant: [0.0, 1.0e-5, 2.0e-5]
      load.torque: {linspace: [-22, 22, 89]}
timeseries: {every: 1}
