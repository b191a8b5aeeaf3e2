"""Run statistics at full resolution: running maxima over every integrator step.

A run's summary (peak torque, largest tip error, largest joint rate,
saturation) must not depend on how often the run is logged, so it is not taken
from the logged samples.  It is the maximum of two parts:

* every integrator step's end, recorded by C++ per-step loggers and reduced
  here by :func:`from_samples` (vectorised; no Python call during the run);
* the instants just *after* each gain update, where the held gains (and so
  the torque) jump and no step ends: :class:`~diagrams.systems.run_monitor.RunMonitor`
  folds them into a running-max vector with :func:`fold`, held as discrete
  state of the diagram, at the gain updater's ticks only.

:func:`combine` takes the larger of the two entry by entry.

The layout of the vector, for n joints::

    [ max|τ_1| .. max|τ_n| | max|e_tip| | max|θ̇_1| .. max|θ̇_n| ]

τ is the commanded joint torque (Nm), e_tip = FK(θ) − x_d the tip tracking
error (m) and θ̇ the joint rates (rad/s).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "RunStats",
    "combine",
    "fold",
    "from_samples",
    "initial",
    "joint_limit_violation_rad",
    "max_rate",
    "peak_abs_torque_Nm",
    "size",
    "unpack",
    "with_torques",
]


def size(n_joints: int) -> int:
    """Length of the running-max vector for ``n_joints`` joints: 2n + 1.

    Parameters
    ----------
    n_joints : int
        n ≥ 1.

    Raises
    ------
    ValueError
        An ``n_joints`` below 1.
    """
    if n_joints < 1:
        raise ValueError(f"n_joints must be >= 1, got {n_joints!r}")
    return 2 * n_joints + 1


def initial(n_joints: int) -> np.ndarray:
    """The running-max vector before any sample: all zeros (every entry is a max of |·|).

    Parameters
    ----------
    n_joints : int
        n ≥ 1.
    """
    return np.zeros(size(n_joints))


def fold(stats, torque_Nm, q_rad, v_rad_s, tip_m, tip_desired_m) -> list:
    """Fold one sample into the running maxima.

    Parameters
    ----------
    stats : sequence of float, length 2n + 1
        The running maxima so far (see the module docstring).
    torque_Nm, q_rad, v_rad_s : sequence of float, length n
        Commanded torque, joint angles and rates at the sample.
    tip_m, tip_desired_m : sequence of float, length 3
        Actual tip position FK(θ) and commanded tip position x_d.

    Returns
    -------
    list of float, length 2n + 1
        The updated maxima.  A non-finite sample raises ``FloatingPointError``
        (it is never folded into a maximum, where ``max`` would hide it).

    Notes
    -----
    Plain floats, not numpy: it runs at every integrator step, where numpy's
    per-call overhead would dominate.
    """
    tau = [abs(float(a)) for a in torque_Nm]
    rates = [abs(float(a)) for a in v_rad_s]
    n = len(tau)
    if len(stats) != size(n) or len(rates) != n or len(q_rad) != n:
        raise ValueError(f"fold: expected stats of {size(n)} and vectors of {n}, got {len(stats)}, {len(q_rad)}, {len(rates)}")
    err = math.dist([float(a) for a in tip_m], [float(a) for a in tip_desired_m])
    sample = tau + [err] + rates
    if not all(math.isfinite(a) for a in sample) or not all(math.isfinite(float(a)) for a in q_rad):
        raise FloatingPointError("non-finite torque, state or tip error")
    return [a if a >= b else b for a, b in zip(sample, (float(s) for s in stats))]


class RunStats(NamedTuple):
    """The running maxima, unpacked."""

    max_abs_torque_Nm: np.ndarray  #: (n,)
    max_tip_error_m: float
    max_abs_joint_rate_rad_s: np.ndarray  #: (n,)


def unpack(stats) -> RunStats:
    """Split a running-max vector into its named parts.

    Parameters
    ----------
    stats : array_like, shape (2n + 1,)
        A running-max vector (see the module docstring).

    Returns
    -------
    RunStats
        With copies of the torque and rate maxima.

    Raises
    ------
    ValueError
        If ``stats`` is not a vector of odd length.
    """
    stats = np.asarray(stats, float)
    n = (stats.shape[0] - 1) // 2
    if stats.shape != (size(n),):
        raise ValueError(f"a running-max vector has odd length 2n + 1, got {stats.shape}")
    return RunStats(stats[:n].copy(), float(stats[n]), stats[n + 1 :].copy())


def from_samples(torque_Nm, q_rad, v_rad_s, tip_m, tip_desired_m) -> RunStats:
    """The maxima over a batch of samples (arrays of shape (k, n) and (k, 3)).

    Parameters
    ----------
    torque_Nm, q_rad, v_rad_s : array_like, shape (k, n)
        Commanded torque (Nm), joint angles (rad) and rates (rad/s); the angles
        are only checked to be finite.
    tip_m, tip_desired_m : array_like, shape (k, 3)
        Actual tip position FK(θ) and commanded tip position x_d (m).

    Returns
    -------
    RunStats

    Raises
    ------
    ValueError
        With no samples (k = 0).
    FloatingPointError
        A non-finite sample, as in :func:`fold`.
    """
    tau = np.abs(np.asarray(torque_Nm, float))
    v = np.abs(np.asarray(v_rad_s, float))
    err = np.linalg.norm(np.asarray(tip_m, float) - np.asarray(tip_desired_m, float), axis=-1)
    if tau.shape[0] == 0:
        raise ValueError("from_samples needs at least one sample")
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(v)) and np.all(np.isfinite(err)) and np.all(np.isfinite(q_rad))):
        raise FloatingPointError("non-finite torque, state or tip error")
    return RunStats(tau.max(axis=0), float(err.max()), v.max(axis=0))


def with_torques(stats: RunStats, torque_Nm) -> RunStats:
    """``stats`` with the |τ| of more torque samples (k, n) folded into its torque maxima.

    For instants where only the torque is new (just after a gain update: the
    state and x_d are those of the step end already counted).  No samples
    (k = 0) change nothing; a non-finite one raises ``FloatingPointError``.

    Parameters
    ----------
    stats : RunStats
        The maxima so far.
    torque_Nm : array_like, shape (k, n)
        Commanded torques (Nm).

    Returns
    -------
    RunStats
    """
    tau = np.abs(np.asarray(torque_Nm, float))
    if tau.shape[0] == 0:
        return stats
    if not np.all(np.isfinite(tau)):
        raise FloatingPointError("non-finite torque")
    return stats._replace(max_abs_torque_Nm=np.maximum(stats.max_abs_torque_Nm, tau.max(axis=0)))


def peak_abs_torque_Nm(stats: RunStats) -> float:
    """The peak torque over all joints, max_i max|τ_i| (Nm): the paper's headline number.

    It is the summary's scalar ``peak_abs_torque_Nm``, beside the per-joint
    ``max_abs_torque_Nm``.

    Parameters
    ----------
    stats : RunStats
        The run's maxima.

    Returns
    -------
    float
        The largest entry of ``stats.max_abs_torque_Nm``.

    Raises
    ------
    ValueError
        If there is no joint.
    """
    tau = np.asarray(stats.max_abs_torque_Nm, float).reshape(-1)
    if tau.size == 0:
        raise ValueError("peak_abs_torque_Nm needs at least one joint")
    return float(tau.max())


def combine(a: RunStats, b: RunStats) -> RunStats:
    """Entry-by-entry maximum of two :class:`RunStats`.

    Parameters
    ----------
    a, b : RunStats
        Of the same number of joints.
    """
    return RunStats(
        np.maximum(a.max_abs_torque_Nm, b.max_abs_torque_Nm),
        max(float(a.max_tip_error_m), float(b.max_tip_error_m)),
        np.maximum(a.max_abs_joint_rate_rad_s, b.max_abs_joint_rate_rad_s),
    )


def max_rate(t_s, y) -> float:
    """Largest |Δy|/Δt between consecutive samples (per unit of y per second).

    Samples at the same instant (Δt ≤ 1e-12 s) are skipped.  On per-step
    samples a jump of Δy shows as Δy/h, h the step after it, so the result
    bounds a smooth signal's rate and flags a jump as large.

    Parameters
    ----------
    t_s : array_like, shape (k,)
        Sample times (s), non-decreasing.
    y : array_like, shape (k,) or (k, m)
        The samples; the maximum is over every column.

    Returns
    -------
    float
        0 with fewer than two samples at distinct instants.
    """
    t = np.asarray(t_s, float)
    y = np.asarray(y, float).reshape(len(t), -1)
    if len(t) < 2:
        return 0.0
    dt = np.diff(t)
    keep = dt > 1e-12
    if not keep.any():
        return 0.0
    rates = np.abs(np.diff(y, axis=0))[keep] / dt[keep, None]
    return float(rates.max())


def joint_limit_violation_rad(q_rad, limits_rad) -> np.ndarray:
    """How far each angle lies outside its joint's limits (rad), 0 inside.

    A joint satisfies its limits [lo, hi] when some 2π-equivalent of its angle
    lies in [lo, hi] (the scenario's ``joint_limits_rad`` rule); the violation
    is the distance, around the circle, to the nearer end.

    Parameters
    ----------
    q_rad : array_like, shape (..., n)
    limits_rad : array_like, shape (n, 2)

    Returns
    -------
    ndarray, shape (..., n)
    """
    q = np.asarray(q_rad, float)
    lim = np.asarray(limits_rad, float)
    lo, hi = lim[:, 0], lim[:, 1]
    two_pi = 2.0 * np.pi
    shifted = lo + np.mod(q - lo, two_pi)  # the 2π-equivalent in [lo, lo + 2π)
    outside = np.minimum(shifted - hi, lo + two_pi - shifted)
    return np.where((hi - lo >= two_pi) | (shifted <= hi), 0.0, np.maximum(outside, 0.0))
