# A small study for scale-out checks (tests/slurm/integration.sh, tests/test_slurm.cpp) and a
# first try of `cyclo slurm`: 6 short jobs (20 ms of simulated time each, a few seconds in all).
study: slurm_small
description: Damping and profile points, 6 short jobs, for Slurm job arrays and shards
case: cases/paper.yaml
set:
  solver.t_end: 0.02
  metrics.window: [0.01, 0.02]
sweep:
  - grid:
      contact.damping: [200, 300, 400]
      profile.points: [400, 800]
