"""Tests of :mod:`diagrams.control.workspace_poles`.

Workspace sweeps: why the paper uses modal control, and how often its gains must be updated.
"""

import math

import numpy as np
import pytest

from helpers import drake_M, loop_poles, ordered
from helpers import equal_hand_poles as hand_poles

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import forward_kinematics, in_complete_orbit_region, tip_jacobian
from diagrams.control.modal import ModalPoles, joint_gains
from diagrams.control.poles import closed_loop_poles, match_poles, relative_pole_error
from diagrams.control.workspace_poles import CONTROLLERS, SweepResult, compare_controllers, mass_change_table, mass_matrix_change, max_pitch_step, nominal_configuration, pitch_drift, plot_pitch_drift, plot_sweep, stale_gain_poles, workspace_configurations, workspace_sweep


# --------------------------------------------------------------------------- #
# Workspace sweeps: modal against constant gains, stale gains, the 5° claim, max_pitch_step.
#
# The batched path is checked against Drake's Linearize + python-control in
# test_poles.py; here the sweep's numbers are checked against closed forms:
#
# * frozen equal-pole gains G = ω²M0, 2ζωM0 on a plant M: M⁻¹Kp and M⁻¹Kr
#   share the eigenvectors of N = M⁻¹M0 (eigenvalues μ > 0), so the loop splits
#   into s² + 2ζωμ s + ω²μ = 0, one per μ.  This covers the ``constant``
#   controller and every stale-gain case.
# --------------------------------------------------------------------------- #
EQUAL_07 = ModalPoles.equal(2.4, 0.7)
EQUAL_1 = ModalPoles.equal(2.4, 1.0)


@pytest.fixture(scope="module")
def sweep07():
    return workspace_sweep(EQUAL_07)


@pytest.fixture(scope="module")
def sweep1():
    return workspace_sweep(EQUAL_1)


def mu_roots(M, M0, omega, zeta):
    """The closed-form poles of frozen gains ω²M0, 2ζωM0 on the plant M (module docstring)."""
    mu = np.real(np.linalg.eigvals(np.linalg.solve(M, M0)))
    b = 2 * zeta * omega * mu
    c = omega**2 * mu
    root = np.sqrt((b * b - 4 * c).astype(complex))
    return np.concatenate([(-b + root) / 2, (-b - root) / 2], axis=-1)


def test_grid_has_ten_thousand_configurations_in_the_complete_orbit_region():
    p, q = workspace_configurations(40)
    assert len(q) >= 10_000
    assert np.all(in_complete_orbit_region(p))
    np.testing.assert_allclose(forward_kinematics(q), p, atol=1e-12)  # IK round trip
    r = np.linalg.norm(p, axis=1)
    assert r.max() <= 0.975 * 2.0 + 1e-12 and r.min() >= 0.1
    np.testing.assert_array_equal(q[:, 2], 0.0)  # θ3 = 0
    assert np.all(q[:, 3] <= 0)  # the fig4 branch, elbow −1
    assert len(q) == 21_050  # the figure the docs quote; no point on the θ3 = 0 grid is near-singular


def test_grid_over_orbit_angles_drops_the_singular_points_on_the_spheres():
    """Off θ3 = 0, points on the Fig. 3 spheres are singular (D = 0); they are dropped,
    so every configuration left has a well-defined stiffness."""
    from diagrams.control.stiffness import cartesian_stiffness

    angles = tuple(np.linspace(-np.pi, np.pi, 13)[:-1])
    _, q_all = workspace_configurations(16, angles, min_singular_value=0.0)
    sigma_all = np.linalg.svd(tip_jacobian(q_all), compute_uv=False)[:, -1]
    assert sigma_all.min() < 1e-9  # the grid does hit the singular boundary
    _, q = workspace_configurations(16, angles)
    sigma = np.linalg.svd(tip_jacobian(q), compute_uv=False)[:, -1]
    assert sigma.min() >= 1e-3
    assert len(q) == len(q_all) - int(np.sum(sigma_all < 1e-3))
    assert np.all(np.isfinite(cartesian_stiffness(q, EQUAL_1)))
    with pytest.raises(ValueError, match="min_singular_value must be finite and >= 0 m/rad, got -1"):
        workspace_configurations(16, min_singular_value=-1)


def test_modal_poles_stay_assigned_everywhere(sweep07, sweep1):
    """ζ = 0.7: 1e-8 relative everywhere.  ζ = 1: the Jordan-block bound of test_poles,
    √(ε κ(M) ‖A‖ ω)/ω ≲ 3e-6 for κ(M) ≤ 1e4, ‖A‖ ≤ 12."""
    assert len(sweep07.q) >= 10_000
    assert sweep07.pole_error("modal").max() <= 1e-8
    assert sweep1.pole_error("modal").max() <= 3e-6


def test_constant_gains_are_exact_at_the_nominal_point_and_spread_elsewhere(sweep07):
    q0 = sweep07.q_nominal
    p0 = compare_controllers(q0[None], EQUAL_07, q0)["constant"][0]
    assert match_poles(p0, EQUAL_07.s_plane())[1].max() <= 1e-8
    wn, zeta = sweep07.frequency_damping("constant")
    # The reason for modal control: ω_n spreads by more than a factor 10, ζ drops below 0.3.
    assert wn.max() / wn.min() > 10
    assert zeta.min() < 0.3
    wn_m, zeta_m = sweep07.frequency_damping("modal")
    np.testing.assert_allclose(wn_m, 2.4, rtol=1e-8)
    np.testing.assert_allclose(zeta_m, 0.7, rtol=1e-8)


def test_constant_gain_poles_are_the_closed_form_mu_roots(sweep07):
    """Sweep poles of the frozen gains = roots of s² + 2ζωμ s + ω²μ (1e-8 relative)."""
    idx = np.arange(0, len(sweep07.q), 997)
    M = mass_matrix(sweep07.q[idx])
    M0 = mass_matrix(sweep07.q_nominal)
    expected = mu_roots(M, M0, 2.4, 0.7)
    for i, k in enumerate(idx):
        got = sweep07.closed_loop_poles["constant"][k]
        _, err = match_poles(got, expected[i])
        assert err.max() <= 1e-8 * np.abs(expected[i]).max()


def test_sweep_poles_equal_drake_at_sample_points(sweep07):
    """Batched sweep = Drake Linearize + control.feedback, for the frozen and the diagonal gains."""
    q0 = sweep07.q_nominal
    Kp, Kr = joint_gains(mass_matrix(q0), EQUAL_07)
    diag = (np.diag(np.diag(Kp)), np.diag(np.diag(Kr)))
    for k in (0, len(sweep07.q) // 2, len(sweep07.q) - 1):
        for name, gains in (("constant", (Kp, Kr)), ("diagonal", diag)):
            ref = closed_loop_poles(sweep07.q[k], gains).poles
            _, err = match_poles(sweep07.closed_loop_poles[name][k], ref)
            assert err.max() <= 1e-8 * np.abs(ref).max()


def test_diagonal_joint_pd_is_stable_everywhere(sweep07):
    """PD gains on a PD M always give a stable loop (Lyapunov: ½vᵀMv + ½eᵀKp e)."""
    for name in CONTROLLERS:
        assert np.all(sweep07.closed_loop_poles[name].real < 0)


def test_table_rows_and_text(sweep1):
    rows = sweep1.table()
    assert [r["controller"] for r in rows] == list(CONTROLLERS)
    modal = rows[0]
    assert modal["configurations"] == len(sweep1.q)
    assert abs(modal["wn_rad_s"]["min"] - 2.4) < 1e-5 and abs(modal["wn_rad_s"]["max"] - 2.4) < 1e-5
    assert modal["unstable"] == 0
    text = sweep1.format_table()
    assert "modal" in text and "diagonal" in text
    with pytest.raises(ValueError, match="controller must be one of"):
        sweep1.frequency_damping("pid")


def test_plots(sweep1, tmp_path):
    fig = plot_sweep(sweep1, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
    assert len(fig.axes) == 4  # three panels and a colour bar
    q = sweep1.q[::400]
    plot_pitch_drift(q, EQUAL_07, path=tmp_path / "drift.png", n_steps=11)
    assert (tmp_path / "drift.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- #
# Stale gains
# --------------------------------------------------------------------------- #
def test_stale_gain_poles_are_the_mu_roots(rng):
    qa = rng.uniform(-np.pi, np.pi, (20, 4))
    qb = qa + rng.normal(0, 0.2, (20, 4))
    p = stale_gain_poles(qa, qb, EQUAL_07)
    expected = mu_roots(mass_matrix(qb), mass_matrix(qa), 2.4, 0.7)
    for i in range(20):
        assert match_poles(p[i], expected[i])[1].max() <= 1e-8 * np.abs(expected[i]).max()


def test_pitch_drift_is_zero_at_zero_step_and_grows(sweep07):
    q = sweep07.q[::50]
    steps = np.radians([0.0, 1.0, 5.0])
    for joint in ("shoulder", "elbow"):
        err, wn_dev, zeta_min = pitch_drift(q, steps, EQUAL_07, joint)
        assert err.shape == (len(q), 3)
        assert err[:, 0].max() <= 1e-8 and wn_dev[:, 0].max() <= 1e-8
        np.testing.assert_allclose(zeta_min[:, 0], 0.7, rtol=1e-8)
        assert np.median(err[:, 2]) > np.median(err[:, 1]) > 0
    with pytest.raises(ValueError, match="joint must be 'shoulder' or 'elbow'"):
        pitch_drift(q, steps, EQUAL_07, "wrist")


# --------------------------------------------------------------------------- #
# The paper's 5° claim
# --------------------------------------------------------------------------- #
def test_mass_change_measures_by_hand():
    q = nominal_configuration()
    d = math.radians(5)
    ch = mass_matrix_change(q[None], d, "shoulder")
    Ma = mass_matrix(q)
    expected = {"spectral": 0.0, "entries": 0.0, "inertia_ratio": 0.0}
    for s in (1, -1):
        qb = q.copy()
        qb[1] += s * d
        Mb = mass_matrix(qb)
        dM = Mb - Ma
        expected["spectral"] = max(expected["spectral"], np.linalg.norm(dM, 2) / np.linalg.norm(Ma, 2))
        D = np.sqrt(np.diag(Ma))
        expected["entries"] = max(expected["entries"], np.max(np.abs(dM) / np.outer(D, D)))
        mu = np.linalg.eigvals(np.linalg.inv(Mb) @ Ma)
        expected["inertia_ratio"] = max(expected["inertia_ratio"], np.max(np.abs(mu - 1)))
    for name, value in expected.items():
        np.testing.assert_allclose(getattr(ch, name)[0], value, rtol=1e-12)


def test_five_degree_claim_over_the_workspace(sweep1):
    """The claim, measured: with ‖ΔM‖₂/‖M‖₂ it holds at every configuration of the
    grid (worst 9.7 %, near the folded arm); term by term (|ΔM_ij|/√(M_ii M_jj))
    it fails at most of them, the more so towards full extension; and the
    pole-relevant eig(M_b⁻¹ M_a) moves by more than 10 % almost everywhere."""
    rows = mass_change_table(sweep1.q)
    everything = rows[-1]
    assert everything["bin"] == "all" and everything["count"] == len(sweep1.q)
    assert sum(r["count"] for r in rows[:-1]) == len(sweep1.q)
    assert everything["spectral"]["max"] < 0.10
    assert everything["spectral"]["under_0.1"] == 1.0
    assert everything["entries"]["under_0.1"] < 0.5
    near_extension, mid = rows[-2], rows[1]
    assert near_extension["entries"]["median"] > mid["entries"]["median"]
    assert everything["inertia_ratio"]["under_0.1"] < 0.1


def test_mass_change_bad_input():
    q = nominal_configuration()[None]
    with pytest.raises(ValueError, match="step_rad must be finite and > 0 rad, got 0"):
        mass_matrix_change(q, 0.0)
    with pytest.raises(ValueError, match="joint must be one of"):
        mass_matrix_change(q, 0.1, "wrist")


# --------------------------------------------------------------------------- #
# max_pitch_step
# --------------------------------------------------------------------------- #
_DIRS = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


def _worst_error(q, step, poles):
    qa = np.repeat(q[None], len(_DIRS), 0)
    qb = qa.copy()
    qb[:, 1] += step * np.array([d[0] for d in _DIRS])
    qb[:, 3] += step * np.array([d[1] for d in _DIRS])
    return relative_pole_error(stale_gain_poles(qa, qb, poles), poles.s_plane()).max()


@pytest.mark.parametrize("poles", [EQUAL_07, EQUAL_1], ids=["zeta0.7", "zeta1"])
def test_max_pitch_step_is_the_tolerance_boundary(poles):
    """At the returned step the worst direction is within the tolerance, and 1e-5 rad
    further it is not (bisection to 1e-6 rad)."""
    q0 = nominal_configuration()
    for tol in (0.02, 0.1):
        step = max_pitch_step(q0, tol, poles)
        assert 0 < step < math.radians(45)
        assert _worst_error(q0, step, poles) <= tol
        assert _worst_error(q0, step + 1e-5, poles) > tol
    assert max_pitch_step(q0, 0.1, poles) > max_pitch_step(q0, 0.02, poles)


def test_max_pitch_step_is_vectorised_and_scales_like_the_tolerance_squared_at_zeta_one(sweep1):
    """Batched = one by one; with ζ = 1 the split of a double pole goes like √e, so the
    step for 4× the tolerance is about 16× (allow 8–32×: M is not linear in the angle)."""
    q = sweep1.q[::2000]
    steps = max_pitch_step(q, 0.05)
    assert steps.shape == (len(q),)
    for i in (0, len(q) - 1):
        assert abs(steps[i] - max_pitch_step(q[i], 0.05)) <= 1e-6
    ratio = max_pitch_step(q[:3], 0.02, EQUAL_1) / max_pitch_step(q[:3], 0.005, EQUAL_1)
    assert np.all((ratio > 8) & (ratio < 32))


def test_max_pitch_step_returns_the_search_limit_when_nothing_breaks():
    q0 = nominal_configuration()
    assert max_pitch_step(q0, 1e6, max_step_rad=0.1) == 0.1


def test_max_pitch_step_bad_input():
    q0 = nominal_configuration()
    with pytest.raises(ValueError, match="tolerance must be finite and > 0, got -0.1"):
        max_pitch_step(q0, -0.1)
    with pytest.raises(ValueError, match="resolution_rad"):
        max_pitch_step(q0, 0.1, resolution_rad=1.0, max_step_rad=0.5)
    with pytest.raises(ValueError, match=r"payload_mass_kg must be in \[0, 100\] kg"):
        max_pitch_step(q0, 0.1, payload_mass_kg=-1.0)


def test_sweep_in_chunks_reports_progress_and_equals_one_batch(sweep1):
    """Chunking changes nothing: the same matrices go through the same LAPACK call."""
    seen = []
    r = workspace_sweep(EQUAL_1, progress=seen.append, chunk=7000)
    assert len(seen) == math.ceil(len(r.q) / 7000) and seen[-1] == 1.0 and np.all(np.diff(seen) > 0)
    for name in CONTROLLERS:
        np.testing.assert_array_equal(r.closed_loop_poles[name], sweep1.closed_loop_poles[name])
    with pytest.raises(ValueError, match="chunk must be an integer >= 1, got 0"):
        workspace_sweep(EQUAL_1, chunk=0)


POLES = ModalPoles.equal(2.4, 0.7)


@pytest.mark.parametrize("payload", [0.0, 100.0])
def test_constant_gains_are_tuned_on_the_loaded_arm(payload):
    """compare_controllers with a payload: the constant gains are ω² M(q0), 2ζω M(q0) of the
    loaded arm, so at q0 their poles are the assigned ones; elsewhere they are the poles of the
    frozen gains on the loaded plant; the diagonal PD uses diag M(q0)."""
    q0 = nominal_configuration()
    qs = np.array([q0, [0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1]])
    out = compare_controllers(qs, POLES, q0, payload_mass_kg=payload)
    M0 = drake_M(q0, payload)
    w, z = 2.4, 0.7
    np.testing.assert_allclose(ordered(out["constant"][0]), hand_poles(w, z), atol=1e-8)
    for k, q in enumerate(qs):
        M = drake_M(q, payload)
        np.testing.assert_allclose(ordered(out["modal"][k]), hand_poles(w, z), atol=1e-8)
        np.testing.assert_allclose(ordered(out["constant"][k]), loop_poles(M, w * w * M0, 2 * z * w * M0), atol=1e-8)
        D0 = np.diag(np.diag(M0))
        np.testing.assert_allclose(ordered(out["diagonal"][k]), loop_poles(M, w * w * D0, 2 * z * w * D0), atol=1e-8)
    if payload:
        # and the payload matters: gains tuned on the empty arm would not place the loaded poles
        M0_empty = drake_M(q0, 0.0)
        wrong = loop_poles(M0, w * w * M0_empty, 2 * z * w * M0_empty)
        assert np.abs(wrong - hand_poles(w, z)).max() > 0.1


def test_sweep_table_statistics_by_hand():
    """ω_n = 1, 2, ..., 101 on every pole of 101 configurations (real poles −k): the
    percentiles of the 808 values are min 1, p5 6, median 51, p95 96, max 101, and ζ = 1."""
    N = 101
    wn = np.arange(1, N + 1, dtype=float)
    poles = np.repeat(-wn[:, None], 8, axis=1).astype(complex)
    res = SweepResult(np.zeros((N, 3)), np.zeros((N, 4)), ModalPoles.equal(1.0, 1.0), np.zeros(4), {"modal": poles})
    (row,) = res.table()
    assert row["wn_rad_s"] == {"min": 1.0, "p5": 6.0, "median": 51.0, "p95": 96.0, "max": 101.0}
    assert row["zeta"] == {"min": 1.0, "p5": 1.0, "median": 1.0, "p95": 1.0, "max": 1.0}
    assert row["unstable"] == 0 and row["zeta_below_0_5"] == 0.0
    assert row["max_pole_error"] == pytest.approx(100.0)  # |−101 − (−1)| / 1


@pytest.mark.parametrize("joint, index", [("shoulder", 1), ("elbow", 3)])
def test_pitch_drift_moves_the_named_pitch_joint(joint, index):
    """Gains ω² M(q), 2ζω M(q) from Drake's M at q, plant at q + Δ on θ2 (shoulder) or θ4
    (elbow): the relative pole error, by hand from the eigenvalues, is pitch_drift's."""
    from diagrams.arm.model import make_plant
    from diagrams.control.workspace_poles import pitch_drift

    plant = make_plant()
    ctx = plant.CreateDefaultContext()

    def M(q):
        plant.SetPositions(ctx, q)
        return plant.CalcMassMatrix(ctx)

    q = np.array([0.2, 0.9, 0.4, -1.4])
    steps = np.radians([-10.0, 5.0, 12.0])
    w, z = 2.4, 0.7
    err, _, zeta_min = pitch_drift(q[None], steps, ModalPoles.equal(w, z), joint)
    root = w * np.sqrt(complex(z * z - 1))
    assigned = np.array([-z * w + root, -z * w - root])
    for k, d in enumerate(steps):
        qb = q.copy()
        qb[index] += d
        Mb = M(qb)
        A = np.block([[np.zeros((4, 4)), np.eye(4)], [-np.linalg.solve(Mb, w * w * M(q)), -np.linalg.solve(Mb, 2 * z * w * M(q))]])
        p = np.linalg.eigvals(A)
        expected = max(min(abs(pi - a) / abs(a) for a in assigned) for pi in p)
        assert err[0, k] == pytest.approx(expected, rel=1e-8)
        assert zeta_min[0, k] == pytest.approx(min(-p.real / abs(p)), rel=1e-8)
        assert expected > 1e-3  # the step does move the poles
