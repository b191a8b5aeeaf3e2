# The paper's payload case before time scaling: 100 kg at the tip, modelled in
# the controller, nominal T = 10 s.  Peak commanded torque ~12 Nm.
description: "100 kg payload at the nominal T = 10 s, poles at 2.4 rad/s"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: -1, shoulder: 1}
payload_mass_kg: 100.0
model_payload: true
