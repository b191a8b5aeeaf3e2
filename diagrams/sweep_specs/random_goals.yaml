# Fig. 4's controller (theta3 = 0, all poles at 2.4 rad/s, T = 10 s) between
# random start and goal points, both with complete orbit capability (Fig. 3);
# a sample whose straight path is infeasible or singular is recorded as
# 'invalid' and not run.  The benchmark benchmarks/bench_sweep.py runs this.
description: "fig4 between random start and goal points in the complete-orbit region"
scenario: fig4
random:
  n: 1000
  seed: 1
  points: {start: complete_orbit, goal: complete_orbit}
