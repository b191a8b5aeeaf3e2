# Fig. 6 of the paper: 100 kg payload, duration stretched by 2 = sqrt(12/3)
# to T = 20 s (eq. 16) and poles lowered to 1.2 rad/s.  Peak torque back to ~3 Nm.
description: "Fig. 6: 100 kg payload, T = 20 s, all poles at 1.2 rad/s"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 20.0
omega_rad_s: 1.2
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: -1, shoulder: 1}
payload_mass_kg: 100.0
model_payload: true
