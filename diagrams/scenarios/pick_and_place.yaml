# Pick a 100 kg payload at one point, carry it to another, release it, and
# return, every duration planned by the paper's procedure (duration_s: auto:
# a 3 Nm peak torque, 0.5 m/s tip speed, poles at the 4/T Hz rule, eq. 16
# iterated against a verifying simulation; see diagrams.planning.task_path, diagrams.studies.move_planning).
# The payload attaches at the start of the carry and detaches at the start of
# the return; the dwells are the grasp, the release and a final settle.
description: "pick and place: 100 kg carried from a pick point to a place point and back home, durations auto"
start: [-0.8, 1.0, 0.6]
task:
  - goal: [0.4, 1.2, -0.6]     # to the pick point, empty-handed
    payload_mass_kg: 0.0
    duration_s: auto
    dwell_s: 1.0               # grasp
  - goal: [-0.6, 1.1, -0.6]    # carry the payload to the place point
    payload_mass_kg: 100.0
    duration_s: auto
    dwell_s: 1.0               # release
  - goal: [-0.8, 1.0, 0.6]     # return home, empty-handed
    payload_mass_kg: 0.0
    duration_s: auto
    dwell_s: 2.0               # settle
