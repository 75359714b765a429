# The first study to run (README): how the derivative increment h and the number of profile
# points N shape the paper's model, at the two dampings of the paper. 30 jobs of 0.5 s of
# simulated time; about a minute on 2 cores. Then, for example:
#   sqlite3 results.db "SELECT profile_fd_step, profile_points, contact_damping, converged,
#                       torque_out_p2p, efficiency FROM v_demo ORDER BY 1, 2, 3"
#   tools/report --db results.db -o report.html
# Each job keeps the shaft torques and speeds every 100 steps (1 ms), for the README's
# Python example and tools/plot timeseries.
study: demo
description: h and N sensitivity of the uniform-discretization model, damping 200 and 300 N s/m
case: cases/paper.yaml
sweep:
  - grid:
      profile.fd_step: {logspace: [1.0e-4, 1.0, 5]}
      profile.points: [1000, 2000, 4000]
      contact.damping: [200, 300]
timeseries: {every: 100, channels: [torque_out, torque_in, omega_in, omega_out]}
