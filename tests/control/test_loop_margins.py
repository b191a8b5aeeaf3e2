"""Per-mode loop margins (diagrams.control.loop_margins) against hand derivations, python-control and Drake.

Hand derivations used here (independent of the module):

* L(s) = (ω² + 2ζωs)/s²: |L(jx)|² = (ω⁴ + 4ζ²ω²x²)/x⁴ = 1 gives
  x⁴ − 4ζ²ω²x² − ω⁴ = 0, so ω_c² = 2ζ²ω² + ω²√(4ζ⁴ + 1); ∠L = −π + atan(2ζx/ω),
  so PM = atan(2ζω_c/ω) and the delay margin is PM/ω_c.
* With a drive a/(s + a): 1 + L = 0 is s³ + a s² + 2ζωa s + ω²a = 0; Routh–Hurwitz
  for s³ + a₂s² + a₁s + a₀ is a₂a₁ > a₀, i.e. a > ω/(2ζ).
"""

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from diagrams.control import loop_margins as mg
from diagrams.control.modal import ModalPoles, joint_gains, modal_decomposition
from diagrams.control.poles import linearize_plant


def hand_crossover(w, z):
    return math.sqrt(2 * z * z * w * w + w * w * math.sqrt(4 * z**4 + 1))


def hand_pm_rad(w, z):
    return math.atan(2 * z * hand_crossover(w, z) / w)


CASES = [(1.2, 1.0), (2.4, 1.0), (2.4, 0.7), (10.0, 2.5), (34.0, 1.0), (0.5, 0.2)]


# --------------------------------------------------------------------------- #
# the closed forms at ζ ≠ 1, against python-control's margin
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("w,z", [(1.2, 0.3), (2.4, 0.7), (10.0, 2.5), (0.5, 0.05)])
def test_closed_forms_match_python_control_margin_away_from_zeta_1(w, z):
    """ω_c, PM and c(ζ) against control.margin of the ideal loop (ζ⁴ and ζ² differ only away from ζ = 1)."""
    gm, pm, _, wgc = control.margin(mg.mode_loop(w, z))
    assert gm == math.inf or gm is None or not math.isfinite(gm)
    assert mg.pd_crossover_rad_s(w, z) == pytest.approx(wgc, rel=1e-6)
    assert mg.pd_crossover_rad_s(w, z) == pytest.approx(hand_crossover(w, z), rel=1e-12)
    assert mg.pd_phase_margin_deg(z) == pytest.approx(pm, rel=1e-6)
    assert mg.pd_delay_margin_constant(z) == pytest.approx(math.radians(pm) * w / wgc, rel=1e-6)
    assert mg.critical_delay_s(w, z, method="pade", pade_order=8) == pytest.approx(mg.pd_delay_margin_constant(z) / w, rel=0.02)


# --------------------------------------------------------------------------- #
# a delay that is a whole number of samples, in floating point
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("k,T", [(3, 0.001), (7, 0.1), (11, 0.1), (3, 0.2), (29, 0.01), (1, 1 / 3)])
def test_a_whole_sample_delay_is_split_as_whole_samples(k, T):
    """k·T in floating point (0.7/0.1 = 6.999…9, 1.1/0.1 = 11.0…02) is k samples and no fraction:
    the discrete loop has the plant's 2 states plus exactly k delay states."""
    assert mg._split_delay(k * T, T) == (k, 0.0)
    L = mg.mode_loop(2.4, 1.0, None, k * T, 1 / T)
    assert L.nstates == 2 + k
    # and it is z^{-k} times the undelayed loop at every frequency
    for x in (0.1, 1.0, 3.0):
        zz = np.exp(1j * x * T)
        assert L(zz) == pytest.approx(mg.mode_loop(2.4, 1.0, None, 0.0, 1 / T)(zz) * zz**-k, rel=1e-9)


def test_a_fractional_delay_keeps_its_fraction():
    m, f = mg._split_delay(2.5e-3, 1e-3)
    assert m == 2 and f == pytest.approx(0.5, abs=1e-9)
    assert mg.mode_loop(2.4, 1.0, None, 2.5e-3, 1e3).nstates == 2 + 3
    m, f = mg._split_delay(0.99e-3, 1e-3)
    assert m == 0 and f == pytest.approx(0.99, abs=1e-9)


# --------------------------------------------------------------------------- #
# margins that agree with the verdict
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("w,z,tau", [(2.4, 1.0, 1.0), (2.4, 0.7, 0.6), (10.0, 2.5, 0.5), (2.4, 1.0, 3.0)])
def test_a_long_delay_gives_the_unwrapped_negative_phase_margin(w, z, tau):
    """PM = atan(2ζω_c/ω) − ω_c τ (hand), not wrapped back by 360°; the loop is unstable, so no GM and DM 0."""
    m = mg.loop_margins(w, z, delay_s=tau)
    wc = hand_crossover(w, z)
    pm = math.degrees(hand_pm_rad(w, z) - wc * tau)
    assert pm < 0 and tau > hand_pm_rad(w, z) / wc
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-9)
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-10)
    assert not m.stable and math.isnan(m.gain_margin) and math.isnan(m.gain_margin_dB) and m.delay_margin_s == 0
    if wc * tau < 6:  # python-control's phase margin (Padé 10, accurate there) is the same angle wrapped into [−180°, 180°)
        _, pm_pc, _, _ = control.margin(control.tf(mg.mode_loop(w, z)) * control.tf(*control.pade(tau, 10)))
        assert abs(math.remainder(m.phase_margin_deg - pm_pc, 360)) < 0.5 and -180 <= pm_pc < 180
        assert m.phase_margin_deg < -180 or tau < 1.0
    d = m.as_dict()
    assert d["gain_margin"] is None and d["gain_margin_dB"] is None and d["phase_margin_deg"] == pytest.approx(pm)


def test_a_short_delay_keeps_a_positive_margin_equal_to_the_hand_value():
    w, z, tau = 2.4, 0.7, 0.1
    m = mg.loop_margins(w, z, delay_s=tau)
    wc = hand_crossover(w, z)
    assert m.stable and m.phase_margin_deg == pytest.approx(math.degrees(hand_pm_rad(w, z) - wc * tau), rel=1e-9)
    assert m.delay_margin_s == pytest.approx(hand_pm_rad(w, z) / wc - tau, rel=1e-9)
    assert 1 < m.gain_margin < math.inf


@pytest.mark.parametrize("w,rate", [(100.0, 1.0), (1000.0, 0.01), (2.4, 0.01)])
def test_a_sampled_loop_without_a_gain_crossover_has_no_margins(w, rate):
    """|L| > 1 up to the Nyquist frequency π·rate: no crossover, no PM, no GM; unstable (eigenvalues by hand)."""
    m = mg.loop_margins(w, 1.0, rate_hz=rate)
    L = mg.mode_loop(w, 1.0, rate_hz=rate)
    x = np.geomspace(1e-6, math.pi * rate * (1 - 1e-9), 400)
    assert np.all(np.abs([L(np.exp(1j * xi / rate)) for xi in x]) > 1)
    eig = np.linalg.eigvals(np.asarray(L.A) - np.asarray(L.B) @ np.asarray(L.C))
    assert np.abs(eig).max() > 1
    assert not m.stable and math.isnan(m.phase_margin_deg) and math.isnan(m.crossover_rad_s) and math.isnan(m.gain_margin)
    d = mg.mode_margins(w, 1.0, None, 0.0, rate)
    assert d["phase_margin_deg"] is None and d["gain_margin"] is None and d["crossover_rad_s"] is None
    assert d["critical_delay_s"] == 0.0 and d["first_unstable_delay_samples"] == 0  # unstable with no delay at all


def test_mode_margins_are_strict_json_when_the_pade_loop_never_goes_unstable():
    """ω = 0.001 rad/s: the exact critical delay PM/ω_c (hand) is ~39.6 s, beyond the 10 s the Padé bisection
    searches, whose 'never' is None, not inf (json.dumps with allow_nan=False accepts the dict)."""
    import json

    d = mg.mode_margins(0.001, 0.1, 0.001, 1e-6, None)
    assert d["critical_delay_pade_s"] is None and d["critical_delay_s"] > mg.DELAY_RANGE_S[1]
    json.dumps(d, allow_nan=False)


VERDICT_CASES = [
    (w, z, b, d, r)
    for w in (0.1, 2.4, 100.0)
    for z in (0.05, 1.0, 10.0)
    for b in (None, 0.05, 50.0)
    for d in (0.0, 0.003, 1.0)
    for r in (None, 1.0, 100.0)
]


# and the corners where a crossover falls on −180° (at the Nyquist frequency, or exactly on the boundary)
VERDICT_CASES = VERDICT_CASES[::3] + [(0.001, 10, None, 0, 0.01), (0.1, 10, None, 0, 1), (100, 0.7, None, 0.003, 100), (100, 1, None, 0, 100)]


@pytest.mark.parametrize("case", VERDICT_CASES)
def test_every_margin_agrees_with_the_stability_verdict(case):
    """Stable: PM > 0, GM > 1, DM > 0.  Unstable: PM ≤ 0 or none, no GM, DM = 0."""
    m = mg.loop_margins(*case)
    if m.stable:
        assert (math.isnan(m.phase_margin_deg) or m.phase_margin_deg > 0) and m.gain_margin > 1 and m.delay_margin_s > 0
    else:
        assert math.isnan(m.gain_margin) and m.delay_margin_s == 0
        assert math.isnan(m.phase_margin_deg) or m.phase_margin_deg <= 0


# --------------------------------------------------------------------------- #
# ideal loop: closed forms
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("w,z", CASES)
def test_ideal_loop_margins_match_the_hand_derivation(w, z):
    m = mg.loop_margins(w, z)
    wc = hand_crossover(w, z)
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-10)
    assert math.radians(m.phase_margin_deg) == pytest.approx(hand_pm_rad(w, z), rel=1e-10)
    assert m.delay_margin_s == pytest.approx(hand_pm_rad(w, z) / wc, rel=1e-10)
    assert m.gain_margin == math.inf and m.stable
    assert mg.critical_delay_s(w, z) == pytest.approx(hand_pm_rad(w, z) / wc, rel=1e-10)
    # the loop python-control builds is the same loop: its frequency response at ω_c has |L| = 1
    assert abs(mg.mode_loop(w, z)(1j * wc)) == pytest.approx(1.0, rel=1e-10)


def test_delay_margin_scales_as_constant_over_omega_for_zeta_1():
    k = math.sqrt(2 + math.sqrt(5))
    c = math.atan(2 * k) / k  # hand value, ≈ 0.6474
    assert c == pytest.approx(0.6474, abs=1e-4)
    assert mg.pd_delay_margin_constant(1.0) == pytest.approx(c, rel=1e-12)
    sweep = mg.critical_delay_sweep([1.2, 2.4, 10.0, 34.0], 1.0)
    np.testing.assert_allclose(sweep["omega_times_delay"], c, rtol=1e-9)
    np.testing.assert_allclose(sweep["critical_drive_bandwidth_hz"], np.array([1.2, 2.4, 10, 34]) / (4 * math.pi), rtol=1e-12)


# --------------------------------------------------------------------------- #
# python-control agrees
# --------------------------------------------------------------------------- #
@pytest.mark.filterwarnings("ignore:stability_margins. Falling back")
@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"drive_bandwidth_hz": 1.0},
        {"drive_bandwidth_hz": 0.5, "delay_s": 0.05},
        {"delay_s": 0.1},
        {"rate_hz": 5.0, "delay_s": 0.05},
        {"rate_hz": 50.0, "drive_bandwidth_hz": 3.0, "delay_s": 0.02},
    ],
)
def test_margins_agree_with_python_control_stability_margins(kw):
    w, z = 2.4, 1.0
    m = mg.loop_margins(w, z, **kw)
    # python-control on the Padé (order 10) loop, or on the exact discrete loop
    gm, pm, _, wpc, wgc, _ = control.stability_margins(mg.mode_loop(w, z, pade_order=10, **kw), epsw=1e-3 * w)
    assert m.crossover_rad_s == pytest.approx(wgc, rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    if math.isfinite(gm):
        assert m.gain_margin == pytest.approx(gm, rel=1e-4)
        assert m.phase_crossover_rad_s == pytest.approx(wpc, rel=1e-4)
    else:
        assert m.gain_margin == math.inf


@pytest.mark.parametrize("kw", [{"delay_s": 0.1}, {"rate_hz": 5.0}, {"rate_hz": 20.0, "delay_s": 0.05, "drive_bandwidth_hz": 2.0}])
def test_gain_margin_is_where_a_scaled_loop_goes_unstable(kw):
    """Brute force: scale the loop by k, bisect k on the closed-loop poles (Padé 10 or exact discrete)."""
    w, z = 2.4, 1.0
    m = mg.loop_margins(w, z, **kw)
    L = mg.mode_loop(w, z, pade_order=10, **kw)

    def stable(k):
        cl = control.feedback(k * L, 1)
        p = control.poles(cl)
        return np.all(np.abs(p) < 1) if L.isdtime() else np.all(p.real < 0)

    lo, hi = 1.0, 100.0
    assert stable(lo) and not stable(hi)
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    assert m.gain_margin == pytest.approx(lo, rel=1e-3)


# --------------------------------------------------------------------------- #
# delay: exact against Padé
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("order", [5, 6, 7])
@pytest.mark.parametrize("w,z,bw", [(2.4, 1.0, None), (34.0, 1.0, None), (10.0, 0.7, 5.0)])
def test_pade_closed_loop_goes_unstable_near_the_exact_critical_delay(w, z, bw, order):
    exact = mg.critical_delay_s(w, z, bw)
    assert exact == pytest.approx(mg.loop_margins(w, z, bw).delay_margin_s, rel=1e-12)
    pade = mg.critical_delay_s(w, z, bw, method="pade", pade_order=order)
    assert pade == pytest.approx(exact, rel=0.02)
    # and directly: the Padé loop's poles at ±3 % of the exact value
    assert mg.closed_loop_stable(w, z, bw, 0.97 * exact, pade_order=order)
    assert not mg.closed_loop_stable(w, z, bw, 1.03 * exact, pade_order=order)


def test_delay_uses_up_the_delay_margin():
    """With a delay τ < τ_crit in the loop, the remaining delay margin is τ_crit − τ (one crossover)."""
    w, z = 10.0, 1.0
    crit = mg.critical_delay_s(w, z, 20.0)
    m = mg.loop_margins(w, z, 20.0, delay_s=0.4 * crit)
    assert m.delay_margin_s == pytest.approx(0.6 * crit, rel=1e-9)
    assert m.stable and m.stable_pade
    m2 = mg.loop_margins(w, z, 20.0, delay_s=1.05 * crit)
    assert not m2.stable and not m2.stable_pade and m2.delay_margin_s == 0 and m2.phase_margin_deg < 0


# --------------------------------------------------------------------------- #
# drive: Routh–Hurwitz
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("w,z", CASES)
def test_drive_boundary_is_routh_hurwitz(w, z):
    a_crit = w / (2 * z)  # rad/s
    assert mg.critical_drive_bandwidth_hz(w, z) == pytest.approx(a_crit / (2 * math.pi), rel=1e-12)
    for factor, expect in ((1.02, True), (0.98, False)):
        a = factor * a_crit
        roots = np.roots([1.0, a, 2 * z * w * a, w * w * a])
        assert bool(np.all(roots.real < 0)) is expect
        assert mg.closed_loop_stable(w, z, a / (2 * math.pi)) is expect
        assert mg.loop_margins(w, z, a / (2 * math.pi)).stable is expect
    # on the boundary the loop oscillates at ω: a root pair ±jω
    roots = np.roots([1.0, a_crit, 2 * z * w * a_crit, w * w * a_crit])
    assert np.min(np.abs(roots - 1j * w)) < 1e-6 * w


@pytest.mark.parametrize("w,delay", [(2.4, 0.1), (34.0, 0.005)])
def test_drive_boundary_with_delay_against_pade_poles(w, delay):
    bw = mg.critical_drive_bandwidth_hz(w, 1.0, delay_s=delay)
    assert bw > w / (4 * math.pi)  # the delay needs a faster drive
    assert mg.closed_loop_stable(w, 1.0, 1.03 * bw, delay, pade_order=8)
    assert not mg.closed_loop_stable(w, 1.0, 0.97 * bw, delay, pade_order=8)


def test_no_drive_is_fast_enough_beyond_the_pure_delay_margin():
    crit = mg.critical_delay_s(2.4, 1.0)
    assert mg.critical_drive_bandwidth_hz(2.4, 1.0, delay_s=1.01 * crit) == math.inf


# --------------------------------------------------------------------------- #
# sampling
# --------------------------------------------------------------------------- #
def test_fast_sampling_tends_to_the_continuous_margins():
    w, z = 2.4, 1.0
    c = mg.loop_margins(w, z)
    d = mg.loop_margins(w, z, rate_hz=10_000.0)
    assert d.phase_margin_deg == pytest.approx(c.phase_margin_deg, rel=1e-3)
    assert d.crossover_rad_s == pytest.approx(c.crossover_rad_s, rel=1e-4)
    assert mg.critical_delay_s(w, z, rate_hz=10_000.0) == pytest.approx(c.delay_margin_s, rel=1e-3)


def test_slower_sampling_is_less_stable_and_costs_about_half_a_sample():
    w, z = 2.4, 1.0
    rates = [1000.0, 100.0, 30.0, 10.0, 5.0]
    crit = [mg.critical_delay_s(w, z, rate_hz=r) for r in rates]
    assert np.all(np.diff(crit) < 0)
    pms = [mg.loop_margins(w, z, rate_hz=r).phase_margin_deg for r in rates]
    assert np.all(np.diff(pms) < 0)
    # the continuous approximation e^{−sT/2}: the ZOH costs about T/2 of delay margin
    tau0 = mg.critical_delay_s(w, z)
    for r, t in zip(rates[:3], crit[:3]):
        assert t == pytest.approx(tau0 - 0.5 / r, abs=0.05 / r)
        assert mg.closed_loop_stable(w, z, None, 0.99 * (tau0 - 0.5 / r), sampling="half_sample", rate_hz=r)


@pytest.mark.parametrize("delay_samples", [0.0, 1.0, 2.5, 0.3])
def test_discrete_delayed_model_matches_brute_force_simulation(delay_samples):
    """The exact ZOH model with a (fractional) delay against solve_ivp of the continuous drive + plant."""
    w, z, bw, rate = 10.0, 1.0, 8.0, 40.0
    T = 1 / rate
    tau = delay_samples * T
    L = mg.mode_loop(w, z, bw, tau, rate)
    Acl = np.asarray(L.A) - np.asarray(L.B) @ np.asarray(L.C)
    a = 2 * math.pi * bw
    Ac = np.array([[0, 1, 0], [0, 0, 1], [0, 0, -a]], float)
    Bc = np.array([0, 0, a], float)
    K = np.array([w * w, 2 * z * w, 0.0])
    x = np.array([0.1, -0.2, 0.0])
    history = {}  # sample index → v[k]
    xs = [x.copy()]
    for k in range(25):
        history[k] = -K @ x
        # input applied on [kT, (k+1)T): v[j] with j T + τ ≤ t, piecewise
        t0 = k * T
        breaks = sorted({t0, (k + 1) * T} | {j * T + tau for j in range(k - 4, k + 1) if t0 < j * T + tau < (k + 1) * T})
        for ta, tb in zip(breaks[:-1], breaks[1:]):
            j = math.floor((0.5 * (ta + tb) - tau) / T + 1e-12)
            v = history.get(j, 0.0)
            x = solve_ivp(lambda t, y: Ac @ y + Bc * v, (ta, tb), x, rtol=1e-11, atol=1e-13).y[:, -1]
        xs.append(x.copy())
    # the discrete model from the same initial state (past inputs zero)
    N = Acl.shape[0]
    xd = np.zeros(N)
    xd[:3] = xs[0]
    for k in range(25):
        xd = Acl @ xd
    np.testing.assert_allclose(xd[:3], xs[-1], atol=1e-8)


def test_discrete_loop_without_delay_is_python_control_c2d():
    w, z, bw, rate = 5.0, 0.8, 4.0, 30.0
    a = 2 * math.pi * bw
    plant = control.ss([[0, 1, 0], [0, 0, 1], [0, 0, -a]], [[0], [0], [a]], [[w * w, 2 * z * w, 0]], 0)
    ref = control.c2d(plant, 1 / rate, method="zoh")
    two = control.c2d(plant, 1 / rate, method="zoh") * control.tf([1], [1, 0, 0], 1 / rate)  # two samples of delay
    for x in (0.3, 3.0, 30.0, 90.0):
        zz = np.exp(1j * x / rate)
        assert mg.mode_loop(w, z, bw, 0.0, rate)(zz) == pytest.approx(ref(zz), rel=1e-9)
        assert mg.mode_loop(w, z, bw, 2 / rate, rate)(zz) == pytest.approx(two(zz), rel=1e-9)


# --------------------------------------------------------------------------- #
# the modal inertia cancels: the 4-DOF loop on Drake's linearised plant
# --------------------------------------------------------------------------- #
Q = np.array([0.3, 1.1, -0.6, -1.4])
POLES = ModalPoles((1.2, 2.4, 5.0, 10.0), (1.0, 0.7, 1.0, 1.5))


def _drake_loop():
    plant = linearize_plant(Q)  # Drake Linearize: A = [[0, I], [0, 0]], B = [[0], [M⁻¹]]
    n = plant.ninputs
    M = np.linalg.inv(np.asarray(plant.B)[n:, :])
    Kp, Kr = joint_gains(M, POLES)
    return plant, M, np.hstack([Kp, Kr])


def test_mimo_loop_on_drake_plant_decouples_into_the_mode_loops():
    plant, M, K = _drake_loop()
    lam, S = modal_decomposition(M)
    assert lam.max() / lam.min() > 5  # the modal inertias differ, yet cancel
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    for x in (0.2, 1.0, 4.0, 25.0):
        Lmimo = K @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B)  # loop broken at the joint torques
        modal = S.T @ Lmimo @ S
        expect = [mg.mode_loop(wi, zi)(1j * x) for wi, zi in zip(POLES.omega_rad_s, POLES.zeta)]
        np.testing.assert_allclose(modal, np.diag(expect), atol=1e-9 * np.abs(expect).max())


def _full_loop_stable(delay_s, bw_hz=None, order=6):
    plant, _, K = _drake_loop()
    n = plant.ninputs
    parts = []
    if delay_s > 0:
        num, den = control.pade(delay_s, order)
        parts.append(control.ss(control.tf(num, den)))
    if bw_hz is not None:
        a = 2 * math.pi * bw_hz
        parts.append(control.ss([[-a]], [[a]], [[1]], [[0]]))
    fwd = control.ss([], [], [], np.eye(n))
    for p in parts:
        fwd = control.series(control.append(*([p] * n)), fwd)
    cl = control.feedback(control.series(fwd, plant), control.ss([], [], [], K))
    return bool(np.all(control.poles(cl).real < 0))


def test_full_4dof_delayed_loop_goes_unstable_at_the_fastest_modes_critical_delay():
    per_mode = [mg.critical_delay_s(w, z, 3.0) for w, z in zip(POLES.omega_rad_s, POLES.zeta)]
    tau = min(per_mode)
    assert tau == per_mode[3]  # ω = 10 rad/s, the fastest mode
    assert _full_loop_stable(0.97 * tau, 3.0)
    assert not _full_loop_stable(1.03 * tau, 3.0)


def test_full_4dof_loop_needs_the_largest_modes_drive_bandwidth():
    bw = max(mg.critical_drive_bandwidth_hz(w, z) for w, z in zip(POLES.omega_rad_s, POLES.zeta))
    assert bw == pytest.approx(10.0 / (4 * math.pi * 1.5))  # mode 4: ω/ζ largest
    assert _full_loop_stable(0.0, 1.02 * bw)
    assert not _full_loop_stable(0.0, 0.98 * bw)


# --------------------------------------------------------------------------- #
# bad input
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize(
    "kw,match",
    [
        ({"omega": 0.0}, "omega"),
        ({"zeta": -1.0}, "zeta"),
        ({"drive_bandwidth_hz": 0.0}, "drive_bandwidth_hz"),
        ({"delay_s": -0.1}, "delay_s"),
        ({"delay_s": float("nan")}, "delay_s"),
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"pade_order": 0}, "pade_order"),
        ({"pade_order": 2.5}, "pade_order"),
        ({"sampling": "tustin", "rate_hz": 10.0}, "sampling"),
    ],
)
def test_bad_arguments_raise_one_line_value_errors(kw, match):
    args = {"omega": 2.4, "zeta": 1.0, **kw}
    with pytest.raises(ValueError, match=match) as info:
        mg.mode_loop(**args)
    assert "\n" not in str(info.value)


def test_stability_agrees_with_the_critical_delay_and_bandwidth_over_random_inputs():
    """Over random (ω, ζ, drive, delay, rate), all four outputs tell one story:
    stable ⇔ delay < critical delay (same drive and rate) ⇔ drive faster than its critical bandwidth."""
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(12):
        w, z = 10 ** rng.uniform(-1, 2), 10 ** rng.uniform(-1, 0.7)
        bw = 10 ** rng.uniform(-1, 2.5)
        rate = None if rng.random() < 0.5 else 10 ** rng.uniform(1, 3)
        tau_crit = mg.critical_delay_s(w, z, bw, rate)
        delay = tau_crit * rng.uniform(0.2, 1.8) if math.isfinite(tau_crit) and tau_crit > 0 else 0.0
        if tau_crit == 0:  # unstable without any delay
            assert not mg.loop_margins(w, z, bw, 0.0, rate).stable
            continue
        if rate is not None and delay * rate > mg.MAX_EIG_DELAY_SAMPLES or abs(delay / tau_crit - 1) < 0.02:
            continue  # near the boundary or on the frequency-domain path
        m = mg.loop_margins(w, z, bw, delay, rate)
        assert m.stable is (delay < tau_crit)
        bw_crit = mg.critical_drive_bandwidth_hz(w, z, delay, rate)
        if math.isfinite(bw_crit) and abs(bw / bw_crit - 1) > 0.02:
            assert m.stable is (bw > bw_crit)
        checked += 1
    assert checked >= 5

