"""Small public pieces that other tests use but do not pin down, each against a hand value.

* :func:`orbit_angle_joint_path` on the path where θ1 turns by more than π
  (tests/test_orbit_reference_unwrap.py): continuous, the closed-form IK mod 2π,
  and unwrapped to ``q_start``;
* :func:`orbit_angle_rates` against the Jacobian of the rotation-matrix model
  (central differences);
* the statistics of :meth:`SweepResult.table` on poles whose ω_n are 1..101;
* :func:`relative_pole_error` by hand; and the positive-definiteness check on a
  mass matrix with one slightly negative eigenvalue.
"""

import math

import numpy as np
import pytest

from diagrams.planning.joint_paths import orbit_angle_joint_path, orbit_angle_rates
from diagrams.arm.kinematics import inverse_kinematics
from diagrams.control.modal import ModalPoles, modal_decomposition
from diagrams.control.poles import relative_pole_error
from diagrams.control.workspace_poles import SweepResult

START, GOAL = np.array([0.74, -0.33, -0.12]), np.array([-1.17, 1.3, 0.63])
THETA3, ELBOW, SHOULDER = 0.94, -1, -1


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def fk_rot(q):
    z = np.array([0.0, 0.0, 1.0])
    return Rz(q[0]) @ Ry(q[1]) @ (z + Rz(q[2]) @ Ry(q[3]) @ z)


def wrapped(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_joint_path_is_continuous_closed_form_and_starts_at_q_start():
    pts = START + np.linspace(0, 1, 400)[:, None] * (GOAL - START)
    q_closed = inverse_kinematics(pts, THETA3, ELBOW, SHOULDER)
    q_start = q_closed[0] + 2 * math.pi * np.array([1.0, -1.0, 0.0, 2.0])
    q = orbit_angle_joint_path(pts, THETA3, ELBOW, SHOULDER, q_start=q_start)
    np.testing.assert_allclose(q[0], q_start, atol=1e-12)
    assert np.abs(np.diff(q, axis=0)).max() < 0.1
    np.testing.assert_allclose(wrapped(q - q_closed), 0.0, atol=1e-12)
    assert np.ptp(q[:, 0]) > math.pi  # θ1 turns by more than π, without wrapping back
    q0 = orbit_angle_joint_path(pts, THETA3, ELBOW, SHOULDER)
    np.testing.assert_allclose(q0[0], q_closed[0], atol=1e-15)


def test_orbit_angle_rates_solve_the_rotation_model(rng):
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 4)
        if abs(math.sin(q[3])) < 0.2 or abs(math.sin(q[1])) < 0.2:
            continue
        v = rng.normal(size=3)
        J = np.stack([(fk_rot(q + h * e) - fk_rot(q - h * e)) / (2 * h) for e in np.eye(4)], -1)
        Jr = J[:, [0, 1, 3]]
        if np.linalg.svd(Jr, compute_uv=False)[-1] < 0.05:
            continue
        for qq, vv in ((q, v), (q[None], v[None])):
            w = orbit_angle_rates(qq, vv).reshape(4)
            assert w[2] == 0.0
            np.testing.assert_allclose(J @ w, v, atol=1e-7)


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


def test_relative_pole_error_by_hand():
    assigned = np.array([-1.0 + 1j, -1.0 - 1j])
    # each computed pole's distance to the nearest assigned one, relative to that one; the worst
    p = np.array([-1.0 + 1.1j, -1.0 - 1j, -1.2 + 1j])
    assert relative_pole_error(p, assigned) == pytest.approx(0.2 / math.sqrt(2), rel=1e-12)


def test_a_slightly_indefinite_mass_matrix_is_refused():
    M = np.diag([2.0, 1.0, 0.5, -0.01])
    with pytest.raises(ValueError, match="positive definite"):
        modal_decomposition(M)
    with pytest.raises(ValueError, match="positive definite"):
        modal_decomposition(np.diag([2.0, 1.0, 0.5, 0.0]))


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


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_gain_inputs_refuse_zero_negative_and_non_finite(bad):
    """ω and ζ must be finite and > 0 on every entry point (0 is on the wrong side of the bound)."""
    from diagrams.control.modal import equal_pole_gains

    M = np.diag([4.0, 3.0, 2.0, 1.0])
    with pytest.raises(ValueError, match=r"omega_rad_s\[2\] must be finite and > 0 rad/s"):
        ModalPoles((1.0, 2.0, bad, 3.0), (1.0,) * 4)
    with pytest.raises(ValueError, match=r"zeta\[3\] must be finite and > 0"):
        ModalPoles((1.0,) * 4, (1.0, 1.0, 1.0, bad))
    with pytest.raises(ValueError, match=r"omega_rad_s must be finite and > 0 rad/s"):
        equal_pole_gains(M, bad, 1.0)
    with pytest.raises(ValueError, match=r"zeta must be finite and > 0"):
        equal_pole_gains(M, 1.0, bad)
    M_bad = M.copy()
    M_bad[1, 2] = bad if not math.isfinite(bad) else math.nan  # a non-finite entry in M
    with pytest.raises(ValueError, match="M must be finite"):
        equal_pole_gains(M_bad, 1.0)


def test_poles_are_stored_as_tuples_of_floats():
    p = ModalPoles(np.array([1, 2, 3, 4]), [0.5, 0.6, 0.7, 0.8])
    assert p.omega_rad_s == (1.0, 2.0, 3.0, 4.0) and p.zeta == (0.5, 0.6, 0.7, 0.8)
    assert all(type(x) is float for x in p.omega_rad_s + p.zeta)


def test_batched_modal_gains_equal_one_at_a_time(rng):
    """A batch (N, 4, 4) of mass matrices gives, item by item, S diag(λ ω²) Sᵀ from numpy's eigh."""
    from diagrams.control.modal import modal_gains

    A = rng.normal(size=(5, 4, 4))
    M = A @ np.swapaxes(A, -1, -2) + 0.5 * np.eye(4)
    poles = ModalPoles((1.0, 2.0, 3.0, 4.0), (0.5, 0.7, 0.9, 1.1))
    Kp, Kr = modal_gains(M, poles)
    for k in range(5):
        lam, S = np.linalg.eigh(M[k])
        np.testing.assert_allclose(Kp[k], S @ np.diag(lam * np.array([1.0, 4.0, 9.0, 16.0])) @ S.T, atol=1e-10 * lam.max() * 16)
        np.testing.assert_allclose(Kr[k], S @ np.diag(2 * lam * np.array([0.5, 1.4, 2.7, 4.4])) @ S.T, atol=1e-10 * lam.max() * 9)
    with pytest.raises(ValueError, match=r"need 4 modal poles for a 4x4 M, got 3"):
        modal_gains(M[0], ModalPoles((1.0,) * 3, (1.0,) * 3))
