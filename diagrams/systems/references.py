"""Joint-space references for the tip path: θ3 held fixed, or resolved rate (eq. 15)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.planning.joint_paths import orbit_angle_reference_point, pseudo_inverse_rates, unwrap_to
from diagrams.planning.orbit_planning import planned_orbit_joint_state


class _AnchoredReference(LeafSystem):
    """A closed-form joint reference, unwrapped to a discrete anchor (base of the two below).

    Declares the ``tip_state`` input (6), the ``desired_state`` output (2n) and
    the unwrap anchor: a discrete state set to ``q_start`` and refreshed to θ_d
    every ``unwrap_period_s``.  A subclass computes [θ_d; θ̇_d] in
    ``_desired_state(context)``, unwrapping to the anchor.
    """

    def __init__(self, q_start, elbow: int, shoulder: int, unwrap_period_s: float):
        super().__init__()
        if not (math.isfinite(unwrap_period_s) and unwrap_period_s > 0):
            raise ValueError(f"unwrap_period_s must be finite and > 0 s, got {unwrap_period_s!r}")
        if elbow not in (1, -1) or shoulder not in (1, -1):
            raise ValueError(f"elbow and shoulder must be +1 or -1, got {elbow!r}, {shoulder!r}")
        q_start = np.asarray(q_start, dtype=float)
        if q_start.ndim != 1 or q_start.size < 1 or not np.all(np.isfinite(q_start)):
            raise ValueError(f"q_start must be a vector of finite angles, got {q_start!r}")
        self._n = q_start.size
        self._elbow = int(elbow)
        self._shoulder = int(shoulder)
        self._tip = self.DeclareVectorInputPort("tip_state", 6)
        self._anchor = self.DeclareDiscreteState(BasicVector(q_start))
        self.DeclarePeriodicDiscreteUpdateEvent(unwrap_period_s, 0.0, self._refresh_anchor)
        self.DeclareVectorOutputPort(
            "desired_state",
            BasicVector(2 * self._n),
            self._calc_desired_state,
            prerequisites_of_calc={self._tip.ticket(), self.xd_ticket()},
        )

    def _desired_state(self, context):  # pragma: no cover - the subclasses define it
        raise NotImplementedError

    def _refresh_anchor(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._anchor).SetFromVector(self._desired_state(context)[: self._n])

    def _calc_desired_state(self, context, output):
        output.SetFromVector(self._desired_state(context))


class OrbitAngleReference(_AnchoredReference):
    """Maps (x_d, ẋ_d) to (θ_d, θ̇_d) in closed form with θ3 held at ``orbit_angle``.

    θ_d is the Fig. 2 solution on the chosen branch (``elbow``, ``shoulder``),
    shifted by the multiples of 2π nearest an *unwrap anchor*; θ̇_d solves the
    tip-velocity equation with θ̇3 = 0.  The anchor is a discrete state, set to
    the start configuration and refreshed to θ_d every ``unwrap_period_s``, so
    the reference stays continuous (no 2π jumps where atan2 wraps) as long as no
    joint moves by π within one period.

    Parameters
    ----------
    q_start : array_like, shape (4,)
        The start configuration (rad), the first anchor.
    orbit_angle : float
        θ3 (rad), held.
    elbow, shoulder : {+1, -1}
        The branch (Fig. 2).
    unwrap_period_s : float
        How often the anchor is refreshed (s).

    Raises
    ------
    ValueError
        An ``unwrap_period_s`` that is not finite and > 0, a branch sign other
        than ±1, or a ``q_start`` that is not a vector of finite angles.

    Input ports
    -----------
    tip_state (6)  [x_d (m), ẋ_d (m/s)]

    Output ports
    ------------
    desired_state (2n)  [θ_d (rad), θ̇_d (rad/s)], n = len(q_start) (the
    closed form is the positioning arm's, so n = 4)
    """

    def __init__(self, q_start, orbit_angle: float = 0.0, elbow: int = -1, shoulder: int = 1, unwrap_period_s: float = 0.1):
        super().__init__(q_start, elbow, shoulder, unwrap_period_s)
        self._theta3 = float(orbit_angle)

    def _desired_state(self, context):
        tip = self._tip.Eval(context).tolist()
        return orbit_angle_reference_point(
            tip[:3],
            tip[3:],
            self._theta3,
            self._elbow,
            self._shoulder,
            context.get_discrete_state_vector().value(),
        )


class ResolvedRateReference(LeafSystem):
    """Resolved-rate reference, eq. (15): continuous state θ_d with θ̇_d = J⁺(θ_d) ẋ_d.

    Starts from ``q_start`` (the project uses the IK of the start point with
    θ3 = 0 on the chosen branch).  J⁺ = Jᵀ(J Jᵀ)⁻¹ minimises |θ̇|₂.

    Parameters
    ----------
    q_start : array_like, shape (n,)
        θ_d(0) (rad); n is the arm's joint count.
    rates : callable(q (n,), tip_velocity (3,)) -> (n,), optional
        J⁺(q) ẋ; default the positioning arm's
        :func:`diagrams.planning.joint_paths.pseudo_inverse_rates`.

    Input ports
    -----------
    tip_state (6)  [x_d (m), ẋ_d (m/s)]; only ẋ_d is used

    Output ports
    ------------
    desired_state (2n)  [θ_d (rad), θ̇_d (rad/s)]
    """

    def __init__(self, q_start, rates=None):
        super().__init__()
        q_start = np.asarray(q_start, dtype=float)
        if q_start.ndim != 1 or q_start.size < 1 or not np.all(np.isfinite(q_start)):
            raise ValueError(f"q_start must be a vector of finite angles, got {q_start!r}")
        self._rates_fn = pseudo_inverse_rates if rates is None else rates
        self._tip = self.DeclareVectorInputPort("tip_state", 6)
        self._state = self.DeclareContinuousState(BasicVector(q_start))
        self.DeclareVectorOutputPort(
            "desired_state",
            BasicVector(2 * q_start.size),
            self._calc_desired_state,
            prerequisites_of_calc={self._tip.ticket(), self.xc_ticket()},
        )

    def _rates(self, context):
        q = context.get_continuous_state_vector().CopyToVector()
        return q, self._rates_fn(q, self._tip.Eval(context)[3:])

    def DoCalcTimeDerivatives(self, context, derivatives):
        """θ̇_d = J⁺(θ_d) ẋ_d (eq. 15), Drake's continuous-state derivative.

        Parameters
        ----------
        context : Context
            This system's context: θ_d is its continuous state, ẋ_d its input.
        derivatives : ContinuousState
            Set to θ̇_d (rad/s).
        """
        _, q_dot = self._rates(context)
        derivatives.get_mutable_vector().SetFromVector(q_dot)

    def _calc_desired_state(self, context, output):
        q, q_dot = self._rates(context)
        output.SetFromVector(np.concatenate([q, q_dot]))


class PlannedOrbitReference(_AnchoredReference):
    """Maps (x_d, ẋ_d) to (θ_d, θ̇_d) in closed form with θ3 = θ3(s) of an orbit plan.

    The path fraction is read off the tip, s = (x_d − x_i)·Δ / |Δ|² and
    ṡ = ẋ_d·Δ / |Δ|² (Δ = x_f − x_i), and
    :func:`diagrams.planning.orbit_planning.planned_orbit_joint_state` gives θ_d at
    θ3(s) and θ̇_d with θ̇3 = θ3'(s) ṡ fed forward; the same function the
    trajectory path samples.  θ_d is unwrapped to the 2π offsets nearest a
    discrete anchor refreshed every ``unwrap_period_s``, as in
    :class:`OrbitAngleReference`.

    Parameters
    ----------
    q_start : array_like, shape (4,)
        The start configuration (rad), the first anchor.
    plan : OrbitPlan
        θ3(s) along the path.
    start, goal : array_like, shape (3,)
        x_i, x_f of the straight tip path (m), to read s off the tip.
    elbow, shoulder : {+1, -1}
        The branch (Fig. 2).
    unwrap_period_s : float
        How often the anchor is refreshed (s).

    Raises
    ------
    ValueError
        An ``unwrap_period_s`` that is not finite and > 0, a branch sign other
        than ±1, or a ``q_start`` that is not a vector of finite angles.

    Input ports
    -----------
    tip_state (6)  [x_d (m), ẋ_d (m/s)]

    Output ports
    ------------
    desired_state (2n)  [θ_d (rad), θ̇_d (rad/s)]
    """

    def __init__(self, q_start, plan, start, goal, elbow: int = -1, shoulder: int = 1, unwrap_period_s: float = 0.1):
        super().__init__(q_start, elbow, shoulder, unwrap_period_s)
        self._plan = plan
        self._start = np.asarray(start, dtype=float)
        delta = np.asarray(goal, dtype=float) - self._start
        d2 = float(delta @ delta)
        self._delta_over_d2 = delta / d2 if d2 > 0 else np.zeros(3)

    def _desired_state(self, context):

        tip = self._tip.Eval(context)
        p, v = tip[:3], tip[3:]
        s = min(max(float((p - self._start) @ self._delta_over_d2), 0.0), 1.0)
        s_dot = float(v @ self._delta_over_d2)
        q, q_dot = planned_orbit_joint_state(p[None], v[None], [s], [s_dot], self._plan, self._elbow, self._shoulder)
        q = unwrap_to(q[0], context.get_discrete_state_vector().value())
        return np.concatenate([q, q_dot[0]])
