# The Fig. 4 path with a sphere in the way of the elbow: with θ3 held at 0 the
# elbow passes through it; redundancy.scheme planned_orbit plans θ3(t) around
# it, keeping every link at least clearance_margin_m = 0.05 m away.
description: "Fig. 4 path with an obstacle at the elbow, θ3(t) planned for clearance"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy:
  scheme: planned_orbit
  # objective: null is planned_orbit's clearance; left unset so that --set redundancy.scheme=orbit_angle
  # (θ3 held, which has no objective) loads without a setting that has no effect
  clearance_margin_m: 0.05
  max_orbit_rate_rad_s: 0.5
  elbow: -1
  shoulder: 1
obstacles:
  - sphere: {center: [-0.13, 0.57, -0.81], radius: 0.15}
payload_mass_kg: 0.0
