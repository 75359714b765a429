# The demo's question with statistics (README, "Ensembles"): do the derivative increment h
# and the number of profile points N change the paper model's torque ripple and efficiency,
# or is a difference between two single runs the chaos of the contacts (MODEL.md §9)? Every
# design point runs as 4 members, wheel 1 starting 0..3 ulps off its conjugate angle; 24
# jobs of 0.5 s, about a minute on 2 cores. Then, for example:
#   sqlite3 -header results.db "SELECT profile_fd_step, profile_points, members,
#     torque_out_p2p_mean, torque_out_p2p_ci95, efficiency_mean, efficiency_ci95
#     FROM s_demo_ensemble"
#   tools/cyclo compare --db results.db --study demo_ensemble --by profile.fd_step
study: demo_ensemble
description: h and N sensitivity of the paper model as ensembles of 4 members
case: cases/paper.yaml
sweep:
  - grid:
      profile.fd_step: [1.0e-4, 1.0e-3, 1.0e-2]
      profile.points: [1000, 2000]
ensemble: {members: 4}
