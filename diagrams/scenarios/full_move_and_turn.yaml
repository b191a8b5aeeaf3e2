# The full 7-DOF arm picks up a 10 kg box and places it elsewhere, turned:
# the tool frame moves along eq. (14) from start to goal while it turns along
# the geodesic from start_rpy to goal_rpy with the same s(t).  All seven modes
# at 2.4 rad/s (as Fig. 4), θ3 held at 0.3 rad, gains updated every 0.25 s;
# the wrist stays bent (θ6 within 0.1 rad of π/2), far from its singularity.
# The payload, a solid box 0.2 x 0.2 x 0.3 m held by its near face, is in the
# controller's model: Ixx = Iyy = m (0.2² + 0.3²) / 12, Izz = m (0.2² + 0.2²) / 12,
# its centre 0.15 m beyond the tool frame along the tool axis.
description: "Full arm: move a 10 kg box 1.65 m and turn it by 1.69 rad, all 7 poles at 2.4 rad/s, T = 10 s"
arm: full
start: [0.7, 0.9, 0.5]
goal: [-0.6, 1.1, -0.5]
start_rpy: [1.5, 0.0, 3.14]
goal_rpy: [3.0, -0.8, 1.57]
duration_s: 10.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1}
payload_mass_kg: 10.0
payload_inertia_kg_m2: [0.10833333333333334, 0.10833333333333334, 0.06666666666666667]
payload_offset_m: 0.15
