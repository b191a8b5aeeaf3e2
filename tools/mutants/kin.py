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
]
