# Fig. 5 of the paper: as Fig. 4, but the joint path comes from the
# pseudo-inverse (resolved rate, eq. 15).  θ3 ends at about 35°.
description: "Fig. 5: pseudo-inverse joint path, all poles at 2.4 rad/s, T = 10 s"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: pseudo_inverse, elbow: -1, shoulder: 1}
payload_mass_kg: 0.0
