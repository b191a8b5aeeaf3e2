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
]
