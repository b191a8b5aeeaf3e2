# Mutants of diagrams/control/real_loop.py (the sampler, delay and drive chain).
CATALOGUE = [
    M("control/real_loop.py", "return 1.0 / (2.0 * math.pi * bandwidth_hz)", "return 1.0 / (math.pi * bandwidth_hz)", "2π dropped to π in the drive time constant"),
    M("control/real_loop.py", "    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):", "    if not (bandwidth_hz > 0):", "dropped finiteness check (bandwidth)"),
    M("control/real_loop.py", "    if not (math.isfinite(rate_hz) and rate_hz > 0):", "    if not (rate_hz >= 0):", "dropped validation (rate)"),
    M("control/real_loop.py", "        if c.delay_samples > 0:", "        if c.delay_samples > 1:", "off-by-one: a one-sample delay becomes a plain hold"),
    M("control/real_loop.py", "DiscreteTimeDelay(h, int(c.delay_samples), n_joints)", "DiscreteTimeDelay(h, int(c.delay_samples) + 1, n_joints)", "one sample of delay too many"),
    M("control/real_loop.py", "    for tk in np.asarray(result.gain_update_times)[1:]:", "    for tk in np.asarray(result.gain_update_times):", "the first update counted as a jump"),
    M("control/real_loop.py", "            steps.append(np.abs(tau[j] - tau[i]))", "            steps.append(tau[j] - tau[i])", "signed step, not its magnitude"),
    M("control/real_loop.py", "        j = int(np.searchsorted(t, tk + window_s - 1e-9))", "        j = int(np.searchsorted(t, tk + 2 * window_s - 1e-9))", "window doubled"),
    M("control/real_loop.py", "        if i < len(t) and j < len(t) and abs(t[i] - tk) < 1e-9:", "        if i < len(t) and j < len(t):", "an update off the logged samples counted"),
]
