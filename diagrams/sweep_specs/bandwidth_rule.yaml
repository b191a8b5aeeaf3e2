# The paper's rule of thumb: the controller bandwidth should be at least 4/T Hz
# (omega >= 8 pi / T rad/s; the paper uses 2.4 rad/s for T = 10 s).  Fig. 4's
# manoeuvre over a grid of durations T and equal-pole frequencies omega; each
# run simulates 2 T (sim_time_s: null).  Plot it with
#   redundant-arm sweep-plot DIR --heatmap duration_s omega_rad_s
description: "4/T Hz bandwidth rule: fig4 over T and omega"
scenario: fig4
set: [sim_time_s=null]
grid:
  duration_s: [5.0, 10.0, 20.0]
  omega_rad_s: [0.6, 1.2, 2.4, 4.8, 9.6]
