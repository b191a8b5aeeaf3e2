# Fig. 4 of the paper: θ3 = 0 constraint, all poles at 2.4 rad/s, T = 10 s.
# The tip lags slightly and converges to the goal; peak commanded torque ~3 Nm.
description: "Fig. 4: orbit angle held at 0, all poles at 2.4 rad/s, T = 10 s"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: -1, shoulder: 1}
payload_mass_kg: 0.0
