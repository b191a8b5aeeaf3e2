"""The quintic minimum-jerk tip path (eq. 14) and the bandwidth rule that goes with it.

    x(t) = x_i + (10τ³ − 15τ⁴ + 6τ⁵)(x_f − x_i),   τ = t / T

Velocity and acceleration are zero at both ends; the same profile is used for
x, y and z, so the path is the straight segment from x_i to x_f.  Before t = 0
the path holds the start, after t = T the goal.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "bandwidth_rule_rad_s",
    "minimum_jerk_profile",
    "quintic_tip_path",
]


def _check_duration(T):
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"duration T must be finite and > 0 s, got {T!r}")


def minimum_jerk_profile(t, T: float):
    """s(t), ṡ(t), s̈(t) of the profile 10τ³ − 15τ⁴ + 6τ⁵, clamped outside [0, T].

    Parameters
    ----------
    t : float or array_like
        Time (s).
    T : float
        Duration (s), > 0.

    Returns
    -------
    s, s_dot, s_ddot : float or ndarray
        Path fraction (1), its rate (1/s) and acceleration (1/s²).
    """
    if isinstance(t, float) and isinstance(T, float) and T > 0 and math.isfinite(T):
        tau = min(max(t / T, 0.0), 1.0)  # scalar fast path (the LeafSystem's case)
    else:
        _check_duration(T)
        tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    tau2 = tau * tau
    s = tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    s_dot = tau2 * (30.0 + tau * (-60.0 + 30.0 * tau)) / T
    s_ddot = tau * (60.0 + tau * (-180.0 + 120.0 * tau)) / (T * T)
    return s, s_dot, s_ddot


def quintic_tip_path(t, start, goal, T: float):
    """Tip position, velocity and acceleration along eq. (14).

    Parameters
    ----------
    t : float or array_like, shape (k,)
        Time (s).
    start, goal : array_like, shape (3,)
        x_i and x_f (m).
    T : float
        Manoeuvre duration (s).

    Returns
    -------
    p, v, a : ndarray, shape (3,) or (k, 3)
        m, m/s and m/s².

    Examples
    --------
    >>> p, v, a = quintic_tip_path(5.0, [0, 0, 0], [1, 0, 0], 10.0)
    >>> float(p[0]), float(v[0])
    (0.5, 0.1875)
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    s, s_dot, s_ddot = minimum_jerk_profile(t, T)
    d = goal - start
    s = np.asarray(s)[..., None]
    # (1 − s)·x_i + s·x_f is exact at both ends, so the goal is held exactly.
    return (1.0 - s) * start + s * goal, np.asarray(s_dot)[..., None] * d, np.asarray(s_ddot)[..., None] * d


def bandwidth_rule_rad_s(T: float) -> float:
    """Hollars' rule: a closed-loop bandwidth of at least 4/T Hz, i.e. ω ≥ 2π·4/T rad/s.

    For the paper's T = 10 s this is 2.51 rad/s; the paper uses 2.4 rad/s, 4.5 %
    below it.

    Parameters
    ----------
    T : float
        The move's duration (s), finite and > 0.

    Raises
    ------
    ValueError
        A ``T`` that is not finite and > 0.
    """
    _check_duration(T)
    return 2.0 * math.pi * 4.0 / T
