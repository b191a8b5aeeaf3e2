"""Realistic one-line mutants of the arm (diagrams/arm/) and planning (diagrams/planning/) modules.

Each must die in its module's own test file (``tools/mutation.py --own``).
"""

CATALOGUE = [
    # ---- planning/task_path.py ------------------------------------------------------------------
    M("planning/task_path.py", "mask = (t >= seg.t_start_s - eps) & (t <= seg.t_end_s + eps)", "mask = (t >= seg.t_start_s - eps) & (t < seg.t_end_s - eps)", "boundary sample dropped from the ending segment"),
    M("planning/task_path.py", "mask = (t >= seg.t_start_s - eps) & (t <= seg.t_end_s + eps)", "mask = (t > seg.t_start_s + eps) & (t <= seg.t_end_s + eps)", "boundary sample dropped from the starting segment"),
    M("planning/task_path.py", "mask = (t >= seg.t_start_s - eps) & (t <= seg.t_end_s + eps)", "mask = (t >= seg.t_start_s - eps) & (t <= seg.t_move_end_s + eps)", "dwell left out of the segment's numbers"),
    M("planning/task_path.py", "peaks = np.abs(tau[mask]).max(axis=0)", "peaks = tau[mask].max(axis=0)", "peak of τ, not of |τ|"),
    M("planning/task_path.py", "            peaks = np.maximum(peaks, extra[k].max_abs_torque_Nm)\n", "", "extra torque maxima not folded in"),
    M("planning/task_path.py", "worst = max(worst, float(extra[k].max_tip_error_m))", "worst = float(extra[k].max_tip_error_m)", "extra tip error replaces the sampled one"),
    M("planning/task_path.py", "m_ctrl = m * (1.0 + e) if scenario.model_payload else 0.0", "m_ctrl = m * (1.0 + e)", "model_payload false ignored"),
    M("planning/task_path.py", "m_ctrl = m * (1.0 + e) if scenario.model_payload else 0.0", "m_ctrl = m * (1.0 - e) if scenario.model_payload else 0.0", "flipped sign of the payload error"),
    M("planning/task_path.py", "        t = r.t_end_s\n", "        t = r.t_move_end_s\n", "next segment starts before the dwell ends"),
    M("planning/task_path.py", "        start = list(seg.goal)\n    return out", "    return out", "every segment starts at the scenario's start"),
    M("planning/task_path.py", "return self.t_start_s + self.duration_s + self.dwell_s", "return self.duration_s + self.dwell_s", "t_end_s off the task's clock"),
    M("planning/task_path.py", "base = dataclasses.replace(segment_scenario(scenario, start, seg.goal, scenario.duration_s, m), controller_payload_error=0.0, model_payload=True)", "base = segment_scenario(scenario, start, seg.goal, scenario.duration_s, m)", "auto plan on the erroneous controller model"),
    M("planning/task_path.py", "        changes.update(omega_rad_s=float(omega_rad_s), modal_poles=[])", "        changes.update(omega_rad_s=float(omega_rad_s))", "auto segment keeps the scenario's modal poles"),
    M("planning/task_path.py", "            tt.shiftRight(tip.end_time())\n", "", "tip reference not shifted in time"),
    # ---- planning/orbit_planning.py -------------------------------------------------------------
    M("planning/orbit_planning.py", "return mask & np.roll(mask, 1, axis=1) & np.roll(mask, -1, axis=1)", "return mask & np.roll(mask, 1, axis=1)", "erosion checks only one neighbour"),
    M("planning/orbit_planning.py", "return np.where((s > 0.0) & (s < 1.0), out, 0.0)", "return np.where((s >= 0.0) & (s <= 1.0), out, 0.0)", "θ3'(s) not zero at s = 0 and 1"),
    M("planning/orbit_planning.py", "nr = int(np.min((holes - j) % M)) - 1  # allowed", "nr = int(np.min((holes - j) % M))  # allowed", "corridor run one cell into a hole"),
    M("planning/orbit_planning.py", "nl = int(np.min((j - holes) % M)) - 1", "nl = int(np.min((j - holes) % M)) - 2", "corridor run one cell short"),
    M("planning/orbit_planning.py", "mask[t] |= (grid >= lo) & (grid <= hi)", "mask[t] |= (grid > lo) & (grid <= hi)", "< for <= at an interval's end"),
    M("planning/orbit_planning.py", "penalty = smooth * (shifts / max(K, 1)) ** 2", "penalty = smooth * (shifts / max(K, 1))", "move penalty not squared"),
    M("planning/orbit_planning.py", "V = np.where(allowed[k], np.minimum(reach, score[k]), -np.inf)", "V = np.where(allowed[k], np.maximum(reach, score[k]), -np.inf)", "bottleneck takes the max, not the min"),
    M("planning/orbit_planning.py", "        j = (j - sh) % M\n", "        j = (j + sh) % M\n", "backtrack walks the shifts the wrong way"),
    M("planning/orbit_planning.py", "    cols = [i for i in range(J.shape[-1]) if i != 2]\n    Jr", "    cols = [i for i in range(J.shape[-1]) if i != 3]\n    Jr", "θ4 column dropped instead of θ3's"),
    M("planning/orbit_planning.py", "    w = ((np.arange(M) - cols[i0]) % M) / span", "    w = ((np.arange(M) - cols[i1]) % M) / span", "interpolation weight from the wrong neighbour"),
    M("planning/orbit_planning.py", "return float(np.clip(1.5 * lag, 0.01, 0.2))", "return float(np.clip(lag, 0.01, 0.2))", "link factor 1.5 dropped"),
    M("planning/orbit_planning.py", "_MAX_ACCEL_FACTOR = 10.0 / math.sqrt(3.0)", "_MAX_ACCEL_FACTOR = 10.0 / 3.0", "wrong constant for max |s̈| T²"),
    M("planning/orbit_planning.py", "s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)", "s = np.atleast_1d(np.asarray(s, dtype=float))", "θ3(s) not clipped to [0, 1]"),
    M("planning/orbit_planning.py", "            return V, back, k\n", "            return V, back, k + 1\n", "dead row off by one"),
    # ---- arm/seven_dof/pose_kinematics.py -------------------------------------------------------
    M("arm/seven_dof/pose_kinematics.py", "wrist = np.where(np.sin(q[..., 5]) < 0, -1, 1)", "wrist = np.where(np.sin(q[..., 5]) <= 0, -1, 1)", "sin θ6 = 0 mapped to wrist −1"),
    M("arm/seven_dof/pose_kinematics.py", "    return p - tool_length_m * R[..., :, 2]\n", "    return p - tool_length_m * R[..., 2, :]\n", "row of R for its z column in wrist_centre"),
    M("arm/seven_dof/pose_kinematics.py", "    w_c = p - tool_length_m * R[..., :, 2]\n", "    w_c = p - tool_length_m * R[..., 2, :]\n", "row of R for its z column in the batch IK"),
    M("arm/seven_dof/pose_kinematics.py", "    w = (x - tool_length_m * r13, y - tool_length_m * r23, z - tool_length_m * r33)", "    w = (x - tool_length_m * r31, y - tool_length_m * r32, z - tool_length_m * r33)", "row of R for its z column in the scalar IK"),
    M("arm/seven_dof/pose_kinematics.py", "    return kin.orbit_angle_limits(wrist_centre(kin.as_points(p), R, tool_length_m), L1=L1, L2=L2)", "    return kin.orbit_angle_limits(kin.as_points(p), L1=L1, L2=L2)", "orbit limits at the tool, not the wrist centre"),
    M("arm/seven_dof/pose_kinematics.py", "return _wrist_angles(R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 0, 2], R[..., 1, 2], R[..., 2, 2], w)", "return _wrist_angles(R[..., 0, 0], R[..., 1, 0], R[..., 0, 1], R[..., 1, 1], R[..., 0, 2], R[..., 1, 2], R[..., 2, 2], w)", "transposed entries in wrist_angles"),
    M("arm/seven_dof/pose_kinematics.py", "_WRIST_SINGULAR_TOL = 1e-12", "_WRIST_SINGULAR_TOL = 1e-6", "wrist singularity tolerance far too loose"),
    M("arm/seven_dof/pose_kinematics.py", "_ROTATION_TOL = 1e-9", "_ROTATION_TOL = 1e-5", "rotation check far too loose"),
    M("arm/seven_dof/pose_kinematics.py", "    bad = (dev > _ROTATION_TOL) | (det < 0)\n", "    bad = dev > _ROTATION_TOL\n", "reflection accepted as a rotation (batch)"),
    M("arm/seven_dof/pose_kinematics.py", "    t6 = np.where(singular, np.where(r33 >= 0.0, 0.0, _PI), np.arctan2(w * s, r33))", "    t6 = np.where(singular, np.where(r33 >= 0.0, 0.0, _PI), np.arctan2(s, r33))", "θ6 ignores the wrist branch"),
    M("arm/seven_dof/pose_kinematics.py", "    m21 = c5 * r21 - s5 * r11\n", "    m21 = c5 * r21 + s5 * r11\n", "flipped sign in θ7 (batch)"),
    M("arm/seven_dof/pose_kinematics.py", "    outside = (a > _PI) | (a <= -_PI)\n", "    outside = (a >= _PI) | (a < -_PI)\n", "wrap to [−π, π) instead of (−π, π]"),
    M("arm/seven_dof/pose_kinematics.py", "    cos = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] - 1.0)", "    cos = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] + 1.0)", "wrong constant in the rotation angle"),
    M("arm/seven_dof/pose_kinematics.py", "    points = (origin, origin, elbow, elbow, wrist, wrist, wrist)", "    points = (origin, origin, origin, elbow, wrist, wrist, wrist)", "θ3's axis through the shoulder in the Jacobian"),
    M("arm/seven_dof/pose_kinematics.py", "FULL_BRANCHES = tuple(FullBranch(b.elbow, b.shoulder, w) for b in BRANCHES for w in (+1, -1))", "FULL_BRANCHES = tuple(FullBranch(b.elbow, b.shoulder, w) for b in BRANCHES for w in (-1, +1))", "wrist branches in the wrong order"),
    M("arm/seven_dof/pose_kinematics.py", "    if not (math.isfinite(tool_length_m) and tool_length_m >= 0):", "    if not math.isfinite(tool_length_m):", "negative tool length accepted"),
]
