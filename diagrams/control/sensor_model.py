"""The joint sensors: encoder quantisation and seeded Gaussian noise on θ and θ̇.

The paper's controller measures the true state.  A real joint reads θ from an
encoder of ``counts`` counts per revolution and θ̇ from a tachometer or from
differences of the encoder's counts, with noise.  With a ``sensor`` in the
scenario, what the modal controller (eq. 9) and the gain updater (eq. 11, M(θ))
measure at the k-th sample instant t_k = k h is

    θ_m = q(θ(t_k)) + σ_θ n_θ,k,        q(θ) = Δ · round(θ / Δ),  Δ = 2π / counts
    θ̇_m = θ̇(t_k) + σ_θ̇ n_θ̇,k                                   (rate_source: tachometer)
    θ̇_m = (q(θ(t_k)) − q(θ(t_{k−1}))) / h + σ_θ̇ n_θ̇,k           (rate_source: encoder_difference)

with n ~ N(0, 1) independent per joint and per sample.  The encoder is at the
joint (after the gear) and counts across turns, so q(θ) is a multiple of Δ
for any θ, not only in one revolution.  Without quantisation
(``counts_per_rev: null``) q is the identity.  The noise is added after the
quantisation (electrical noise on the read-out); the encoder_difference rate
is formed from the quantised angles without their noise, and its own noise is
σ_θ̇.  The plant's true state still feeds the loggers, the run monitor and the
summary's tracking error.

Clock
-----
The noise sample n_k is drawn for the sample instant k h, with h the
controller's period 1/``controller.rate_hz``; the sampled controller's
zero-order hold then samples the measurement at the same instants, with no
added delay.  The continuous controller (``rate_hz: null``) with a sensor sees
the measurement sampled every ``sensor.sample_period_s`` (default 1 ms) and
held, since noise and counts exist only at samples.

Reproducibility
---------------
The noise of sample k is row k mod B of block ⌊k / B⌋ (B = :data:`NOISE_BLOCK`),
drawn by ``numpy.random.default_rng([seed, block])``: a pure function of
(seed, k), so two runs with the same seed measure the same values whatever
their length, step sizes or evaluation order, and different seeds differ.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = [
    "NOISE_BLOCK",
    "RATE_SOURCES",
    "PreparedSensor",
    "check_sensor",
    "encoder_resolution_rad",
    "measure",
    "measure_prepared",
    "noise_row",
    "quantize",
    "quantize_angle",
    "sample_index",
    "sensor_is_ideal",
    "sensor_period_s",
]

#: Values of ``sensor.rate_source``.
RATE_SOURCES = ("tachometer", "encoder_difference")
#: Rows per block of seeded noise (see the module notes).
NOISE_BLOCK = 4096
#: Allowed encoder counts per revolution.
COUNTS_RANGE = (4, 2**31)
#: Allowed noise standard deviations: θ (rad), θ̇ (rad/s).
ANGLE_NOISE_RANGE_RAD = (0.0, 1.0)
RATE_NOISE_RANGE_RAD_S = (0.0, 100.0)
#: Allowed seeds.
SEED_RANGE = (0, 2**32 - 1)
#: Allowed sensor sample periods with a continuous controller (s).
SAMPLE_PERIOD_RANGE_S = (1e-5, 0.1)


def encoder_resolution_rad(counts_per_rev: int | None) -> float:
    """One count of an encoder of ``counts_per_rev`` counts per revolution (rad): 2π / counts; 0 if None.

    Parameters
    ----------
    counts_per_rev : int or None
        Counts per revolution (≥ 1); None for no encoder.

    Raises
    ------
    ValueError
        A count that is not an integer ≥ 1.
    """
    if counts_per_rev is None:
        return 0.0
    if not (isinstance(counts_per_rev, (int, np.integer)) and counts_per_rev >= 1):
        raise ValueError(f"encoder counts per revolution must be an integer >= 1, got {counts_per_rev!r}")
    return 2.0 * math.pi / int(counts_per_rev)


def quantize_angle(theta, counts_per_rev: int | None):
    """θ rounded to the nearest encoder count (rad); θ itself without an encoder (None).

    The error |q(θ) − θ| is at most half a count, π / counts.

    Parameters
    ----------
    theta : array_like
        Joint angles θ (rad).
    counts_per_rev : int or None
        As for :func:`encoder_resolution_rad`.

    Returns
    -------
    ndarray
        A new array, the shape of ``theta``.
    """
    theta = np.asarray(theta, float)
    delta = encoder_resolution_rad(counts_per_rev)
    if delta == 0.0:
        return theta.copy()
    return delta * np.round(theta / delta)


def sample_index(t: float, period_s: float) -> int:
    """The index k of the sample whose hold [k h, (k+1) h) contains t (robust to rounding at k h).

    Parameters
    ----------
    t : float
        Time (s).
    period_s : float
        The sample period h (s).
    """
    return int(math.floor(t / period_s + 1e-6))


@lru_cache(maxsize=64)
def _noise_block(seed: int, block: int, width: int) -> np.ndarray:
    out = np.random.default_rng([int(seed), int(block)]).standard_normal((NOISE_BLOCK, width))
    out.setflags(write=False)
    return out


def noise_row(seed: int, k: int, width: int) -> np.ndarray:
    """The standard normal noise of sample k (``width`` values), a pure function of (seed, k).

    Parameters
    ----------
    seed : int
        The sensor's seed.
    k : int
        The sample index, ≥ 0.
    width : int
        How many values (2n: θ then θ̇).

    Returns
    -------
    ndarray, shape (width,)
        Read-only: a row of the cached block of :data:`NOISE_BLOCK` samples.

    Raises
    ------
    ValueError
        A negative ``k``.
    """
    if k < 0:
        raise ValueError(f"sample index must be >= 0, got {k}")
    return _noise_block(int(seed), k // NOISE_BLOCK, int(width))[k % NOISE_BLOCK]


def measure(x, previous_q, config, k: int, period_s: float) -> np.ndarray:
    """The measured state [θ_m; θ̇_m] of sample k from the true state ``x`` = [θ; θ̇].

    Parameters
    ----------
    x : array_like, shape (2n,)
        The true state at t_k.
    previous_q : array_like, shape (n,)
        q(θ(t_{k−1})), the quantised angle of the previous sample (used by
        ``rate_source: encoder_difference``).
    config : SensorConfig
    k : int
        The sample index (selects the noise).
    period_s : float
        The sample period h (s).
    """
    x = np.asarray(x, float)
    return measure_prepared(x, np.asarray(previous_q, float), PreparedSensor.of(config, x.size // 2), int(k), float(period_s))


class PreparedSensor:
    """The numbers of a SensorConfig that :func:`measure_prepared` needs, computed once.

    Build with :meth:`of`; :func:`measure` prepares one for each call,
    :class:`~diagrams.systems.joint_sensor.JointSensor` once.
    """

    __slots__ = ("delta", "std_q", "std_v", "seed", "difference", "noisy", "scale")

    @classmethod
    def of(cls, config, n_joints: int):
        """Prepare ``config`` for an arm of ``n_joints`` joints.

        Parameters
        ----------
        config : SensorConfig
            The scenario's ``sensor``.
        n_joints : int
            n; the noise scale is [σ_θ (n); σ_θ̇ (n)].

        Returns
        -------
        PreparedSensor
        """
        p = cls()
        p.delta = encoder_resolution_rad(config.counts_per_rev)
        p.std_q, p.std_v = float(config.angle_noise_std_rad), float(config.rate_noise_std_rad_s)
        p.seed = int(config.seed)
        p.difference = config.rate_source == "encoder_difference"
        p.noisy = p.std_q > 0 or p.std_v > 0
        p.scale = np.repeat([p.std_q, p.std_v], int(n_joints))  # [σ_θ (n); σ_θ̇ (n)]
        return p


def quantize(theta: np.ndarray, delta: float) -> np.ndarray:
    """θ rounded to the nearest multiple of the encoder resolution ``delta`` (rad); a copy when ``delta`` is 0.

    Parameters
    ----------
    theta : ndarray
        Joint angles θ (rad).
    delta : float
        Δ = 2π / counts (rad), or 0 for no encoder.
    """
    return delta * np.rint(theta / delta) if delta else theta.copy()


def measure_prepared(x: np.ndarray, previous_q: np.ndarray, p: PreparedSensor, k: int, h: float) -> np.ndarray:
    """:func:`measure` with the sensor's numbers prepared (:class:`PreparedSensor`), for a LeafSystem's every sample.

    Parameters
    ----------
    x : ndarray (2n,)
        The true state [θ; θ̇].
    previous_q : ndarray (n,)
        The previous sample's quantised angles (for ``encoder_difference``).
    p : PreparedSensor
    k : int
        The sample index (its noise row).
    h : float
        The sample period (s).

    Returns
    -------
    ndarray (2n,)
        The measured state [θ_m; θ̇_m].
    """
    n = x.size // 2
    out = x.copy()
    if p.delta:
        out[:n] = p.delta * np.rint(x[:n] / p.delta)
    if p.difference:
        out[n:] = (out[:n] - previous_q) / h
    if p.noisy:
        out += p.scale * noise_row(p.seed, k, 2 * n)
    return out


def sensor_is_ideal(config) -> bool:
    """True if ``config`` measures the true state (the paper's case): no counts, no noise, tachometer.

    Parameters
    ----------
    config : SensorConfig
        The scenario's ``sensor``.
    """
    return (
        config.counts_per_rev is None
        and config.angle_noise_std_rad == 0
        and config.rate_noise_std_rad_s == 0
        and config.rate_source == "tachometer"
    )


def sensor_period_s(scenario) -> float:
    """The sensor's sample period (s): the controller's when it is sampled, else ``sensor.sample_period_s``.

    Parameters
    ----------
    scenario : diagrams.config.scenario.Scenario
        Its ``controller.rate_hz`` and ``sensor.sample_period_s`` are read.
    """
    rate = scenario.controller.rate_hz
    return 1.0 / rate if rate is not None else float(scenario.sensor.sample_period_s)


def _range(name, value, lo, hi, unit):
    unit = f" {unit}" if unit else ""
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"scenario field '{name}' must be in [{lo:g}, {hi:g}]{unit}, got {value!r}")


def check_sensor(config, where: str = "sensor") -> None:
    """Raise a one-line ValueError naming the first out-of-range field of ``config``.

    Parameters
    ----------
    config : SensorConfig
        The scenario's ``sensor``.
    where : str
        The scenario key the message names the fields under.

    Raises
    ------
    ValueError
        The first field out of its range, or an unknown ``rate_source``.
    """
    c = config
    if c.counts_per_rev is not None and not (COUNTS_RANGE[0] <= c.counts_per_rev <= COUNTS_RANGE[1]):
        raise ValueError(
            f"scenario field '{where}.counts_per_rev' must be null or an integer in [{COUNTS_RANGE[0]}, {COUNTS_RANGE[1]}], "
            f"got {c.counts_per_rev!r}"
        )
    _range(f"{where}.angle_noise_std_rad", c.angle_noise_std_rad, *ANGLE_NOISE_RANGE_RAD, "rad")
    _range(f"{where}.rate_noise_std_rad_s", c.rate_noise_std_rad_s, *RATE_NOISE_RANGE_RAD_S, "rad/s")
    if not (SEED_RANGE[0] <= c.seed <= SEED_RANGE[1]):
        raise ValueError(f"scenario field '{where}.seed' must be an integer in [0, {SEED_RANGE[1]}], got {c.seed!r}")
    if c.rate_source not in RATE_SOURCES:
        raise ValueError(f"scenario field '{where}.rate_source' must be one of {', '.join(RATE_SOURCES)}; got {c.rate_source!r}")
    _range(f"{where}.sample_period_s", c.sample_period_s, *SAMPLE_PERIOD_RANGE_S, "s")
