# A speed sweep of the paper's gearbox (22 N m, exact contact, the paper's friction and
# damping): efficiency and transmission error from 100 to 3000 rpm, each after the 0.2 s
# ramp, over 0.25-0.5 s.
study: design_speed
description: Efficiency and transmission error against input speed (dynamic, 22 N m)
case: ../cases/paper.yaml
set: {contact.search: exact}
sweep:
  - grid: {drive.speed_rpm: [100, 250, 500, 1000, 1500, 2000, 3000]}
timeseries: {every: 10, channels: [te, torque_in, torque_out, omega_in]}
