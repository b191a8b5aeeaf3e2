"""Realistic one-line mutants of the control area (issue 24): loop margins, sensor, wall, tip contact,
dc drive, friction, preflight and stiffness.  ``M`` is provided by tools/mutation.py.

Each is killed by its module's own test file (``--own``); the kind says what went wrong.
"""

CATALOGUE = [
    # ---- loop_margins ------------------------------------------------------------------------
    M("control/loop_margins.py", "return omega * math.sqrt(2 * zeta**2 + math.sqrt(4 * zeta**4 + 1))", "return omega * math.sqrt(2 * zeta**2 + math.sqrt(4 * zeta**2 + 1))", "ζ⁴ written as ζ² in the crossover"),
    M("control/loop_margins.py", "    m = int(math.floor(ratio + 1e-12))\n", "    m = int(math.floor(ratio))\n", "dropped rounding guard in the delay split"),
    M("control/loop_margins.py", "    return m, (0.0 if f < 1e-12 else f)", "    return m, f", "dropped rounding guard on the fraction"),
    M("control/loop_margins.py", "    ph = ph + 2 * math.pi * round((-math.pi - ph[0]) / (2 * math.pi))\n", "", "phase not anchored at -180 deg (wrapped by 360)"),
    M("control/loop_margins.py", "    return ph + 2 * math.pi * round((ref - ph) / (2 * math.pi))", "    return ph", "phase at the crossover wrapped, not unwrapped"),
    M("control/loop_margins.py", "    for i in np.nonzero(np.floor(k[:-1]) != np.floor(k[1:]))[0] if stable else ():", "    for i in np.nonzero(np.floor(k[:-1]) != np.floor(k[1:]))[0]:", "gain margin reported for an unstable loop"),
    M("control/loop_margins.py", "        gm, wpc = (math.inf if stable else math.nan), math.nan", "        gm, wpc = math.inf, math.nan", "infinite gain margin for an unstable loop"),
    M("control/loop_margins.py", "        wc, pm, dm = math.nan, math.nan, (math.inf if stable else 0.0)", "        wc, pm, dm = math.nan, math.inf, (math.inf if stable else 0.0)", "infinite PM without a crossover"),
    M("control/loop_margins.py", "    if stable and any(p == 0.0 for p in pms):\n        stable = False", "    if stable and any(p == 0.0 for p in pms):\n        stable = True", "a loop on the boundary called stable"),
    M("control/loop_margins.py", "            (int(math.floor(tau * rate_hz + 1e-9)) + 1 if tau > 0 else 0)", "            (int(math.floor(tau * rate_hz + 1e-9)) + 1)", "first unstable delay 1 sample for an unstable loop"),
    M("control/loop_margins.py", "    k = pd_crossover_rad_s(1.0, zeta)\n    return math.atan(2 * zeta * k) / k", "    k = pd_crossover_rad_s(1.0, zeta)\n    return math.atan(2 * zeta * k)", "delay margin constant not divided by ω_c"),
    M("control/loop_margins.py", "    lo = min(lo, 1e-3 * hi)  # a Nyquist", "    lo = lo  # a Nyquist", "grid below a low Nyquist frequency"),
    # ---- sensor_model ------------------------------------------------------------------------
    M("control/sensor_model.py", "    return int(math.floor(t / period_s + 1e-6))", "    return int(math.floor(t / period_s))", "dropped rounding guard at t = k h"),
    M("control/sensor_model.py", "    return int(math.floor(t / period_s + 1e-6))", "    return int(round(t / period_s))", "round for floor in the sample index"),
    M("control/sensor_model.py", "    return int(math.floor(t / period_s + 1e-6))", "    return int(math.floor(t / period_s + 1e-6)) + 1", "off-by-one sample index"),
    M("control/sensor_model.py", "    return int(math.floor(t / period_s + 1e-6))", "    return int(math.floor(t / period_s + 0.5e-1))", "rounding guard far too loose"),
    M("control/sensor_model.py", "    return 2.0 * math.pi / int(counts_per_rev)", "    return math.pi / int(counts_per_rev)", "π for 2π in the encoder resolution"),
    M("control/sensor_model.py", "        and config.rate_source == \"tachometer\"\n", "", "an encoder-difference rate called ideal"),
    M("control/sensor_model.py", "    return 1.0 / rate if rate is not None else float(scenario.sensor.sample_period_s)", "    return float(scenario.sensor.sample_period_s)", "the sensor's own period under a sampled controller"),
    M("control/sensor_model.py", "        out[n:] = (out[:n] - previous_q) / h", "        out[n:] = (previous_q - out[:n]) / h", "backward difference with the wrong sign"),
    M("control/sensor_model.py", "    p.scale = np.repeat([p.std_q, p.std_v], int(n_joints))", "    p.scale = np.tile([p.std_q, p.std_v], int(n_joints))", "noise scales interleaved, not [σ_θ; σ_θ̇]"),
    # ---- wall --------------------------------------------------------------------------------
    M("control/wall.py", "    return np.asarray(point, float) - float(depth_m) * unit_normal(normal)", "    return np.asarray(point, float) + float(depth_m) * unit_normal(normal)", "goal in front of the wall, not behind"),
    M("control/wall.py", "    return float(depth_m * n @ np.asarray(K, float) @ n)", "    return float(depth_m * np.trace(np.asarray(K, float)))", "trace of K for nᵀKn"),
    M("control/wall.py", "    return float(depth_m / (compliance + 1.0 / wall_stiffness_N_m))", "    return float(depth_m / compliance)", "wall compliance dropped from the sliding force"),
    M("control/wall.py", "    return n / length", "    return n", "normal not normalised"),
    M("control/wall.py", "    window = t >= t[-1] - fraction * (t[-1] - t[0])", "    window = t >= t[0] + fraction * (t[-1] - t[0])", "steady window at the start of the run"),
    M("control/wall.py", "    spread = float(w.max() - w.min())", "    spread = float(w.max() - w.mean())", "spread measured from the mean"),
    M("control/wall.py", "    if not length > 1e-12:", "    if not length > 0:", "zero-normal check weakened"),
    M("control/wall.py", "point_stiffness=2.0 * float(wall.stiffness_N_m)", "point_stiffness=float(wall.stiffness_N_m)", "each geometry at k, the pair at k/2"),
    # ---- tip_contact -------------------------------------------------------------------------
    M("systems/tip_contact.py", "        elif info.bodyA_index() == tip_body_index:\n            f -= info.contact_force()", "        elif info.bodyA_index() == tip_body_index:\n            f += info.contact_force()", "wrong sign with the tip as body A"),
    M("systems/tip_contact.py", "        if info.bodyB_index() == tip_body_index:\n            f += info.contact_force()", "        if info.bodyB_index() == tip_body_index:\n            f -= info.contact_force()", "wrong sign with the tip as body B"),
    M("systems/tip_contact.py", "        elif info.bodyA_index() == tip_body_index:", "        else:", "other bodies' contacts counted"),
    M("systems/tip_contact.py", "    for i in range(contact_results.num_point_pair_contacts()):", "    for i in range(min(1, contact_results.num_point_pair_contacts())):", "only the first contact pair summed"),
    # ---- dc_motor ----------------------------------------------------------------------------
    M("control/dc_motor.py", "    return config.inductance_H * wc, config.resistance_ohm * wc", "    return config.resistance_ohm * wc, config.inductance_H * wc", "swapped PI gains"),
    M("control/dc_motor.py", "    return config.gear_ratio**2 * config.rotor_inertia_kg_m2", "    return config.gear_ratio * config.rotor_inertia_kg_m2", "N for N² in the reflected inertia"),
    M("control/dc_motor.py", "    A = np.block([[-(kp + R) / L * I, ki / L * I], [-I, Z]])", "    A = np.block([[-(kp - R) / L * I, ki / L * I], [-I, Z]])", "flipped sign of the armature resistance"),
    M("control/dc_motor.py", "[I / (N * kt), Z, Z]])", "[I / kt, Z, Z]])", "gear ratio dropped from the integrator input"),
    M("control/dc_motor.py", "    C = np.hstack([N * kt * I, Z])", "    C = np.hstack([kt * I, Z])", "gear ratio dropped from the joint torque"),
    M("control/dc_motor.py", "Z, -ke * N / L * I]", "Z, ke * N / L * I]", "back-EMF with the wrong sign"),
    M("control/dc_motor.py", "    wc = 2.0 * math.pi * config.current_bandwidth_hz", "    wc = config.current_bandwidth_hz", "Hz for rad/s in the current loop"),
    M("control/dc_motor.py", "        if not (math.isfinite(value) and lo <= value <= hi):", "        if not (math.isfinite(value) and lo < value <= hi):", "< for <= at the lower bound"),
    # ---- friction ----------------------------------------------------------------------------
    M("control/friction.py", "    return np.asarray(viscous_Nm_s_rad, float) * v + np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)", "    return np.asarray(viscous_Nm_s_rad, float) * v + np.asarray(coulomb_Nm, float) * np.tanh(v * smoothing_velocity_rad_s)", "v·v_s for v/v_s"),
    M("control/friction.py", "    return np.asarray(viscous_Nm_s_rad, float) * v + np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)", "    return np.asarray(viscous_Nm_s_rad, float) * v - np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)", "Coulomb friction with the wrong sign"),
    M("control/friction.py", "    return np.asarray(viscous_Nm_s_rad, float) * v + np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)", "    return np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)", "viscous term dropped"),
    M("control/friction.py", "    if v.size != n or not np.all(np.isfinite(v)) or np.any(v < 0):", "    if v.size != n or not np.all(np.isfinite(v)):", "negative friction accepted"),
    M("control/friction.py", "        v = np.full(n, float(v[0]))", "        v = np.full(1, float(v[0]))", "one number not broadcast to every joint"),
    M("control/friction.py", "        v = self.get_input_port(0).Eval(context)[self._n :]", "        v = self.get_input_port(0).Eval(context)[: self._n]", "positions read as velocities"),
    M("control/friction.py", "    if not (math.isfinite(smoothing_velocity_rad_s) and smoothing_velocity_rad_s > 0):", "    if not math.isfinite(smoothing_velocity_rad_s):", "zero smoothing velocity accepted"),
    # ---- preflight ---------------------------------------------------------------------------
    M("simulation/preflight.py", "complex(-dc.resistance_ohm / dc.inductance_H)]", "complex(-dc.inductance_H / dc.resistance_ohm)]", "L/R for R/L in the armature pole"),
    M("simulation/preflight.py", "    return [complex(-2.0 * math.pi * dc.current_bandwidth_hz), complex", "    return [complex(-dc.current_bandwidth_hz), complex", "Hz for rad/s in the current loop pole"),
    M("simulation/preflight.py", "    rate = s.wall.friction * stick_force_N(K, n, d) * inv_m / s.wall.stiction_tolerance_m_s", "    rate = s.wall.friction * stick_force_N(K, n, d) * inv_m * s.wall.stiction_tolerance_m_s", "stiction tolerance multiplied, not divided"),
    M("simulation/preflight.py", "    rate = s.wall.friction * stick_force_N(K, n, d) * inv_m / s.wall.stiction_tolerance_m_s", "    rate = stick_force_N(K, n, d) * inv_m / s.wall.stiction_tolerance_m_s", "friction coefficient dropped"),
    M("simulation/preflight.py", "    if d <= 0:\n        return 0.0, 0.0", "    if d < -1e9:\n        return 0.0, 0.0", "a goal in front of the wall counted as pushing"),
    M("simulation/preflight.py", "    d0 = max(float((np.asarray(s.start, float) - point) @ n), 0.0)", "    d0 = 0.0", "the start's distance from the wall ignored"),
    M("simulation/preflight.py", "    pushing = min(T, max(T - s.duration_s, 0.0) + min(s.duration_s, T) * d / (d + d0))", "    pushing = max(T - s.duration_s, 0.0)", "the move past the plane not counted"),
    M("simulation/preflight.py", "        if friction_steps > steps:", "        if friction_steps > 10 * steps:", "friction bound ignored unless ten times the others"),
    M("simulation/preflight.py", "    if s.simulator.integration_scheme not in _IMPLICIT:\n        rate, pushing", "    if True:\n        rate, pushing", "friction counted for implicit integrators"),
    M("simulation/preflight.py", "    if s.wall is None or s.task or s.wall.friction == 0:", "    if s.wall is None or s.task:", "a frictionless wall bounded by friction"),
    M("simulation/preflight.py", "    inv_m = float(np.linalg.eigvalsh(J @ np.linalg.solve(mass_matrix(q, s.payload_mass_kg), J.T)).max())", "    inv_m = float(np.linalg.eigvalsh(J @ np.linalg.solve(mass_matrix(q, s.payload_mass_kg), J.T)).min())", "heaviest direction for the lightest"),
]
