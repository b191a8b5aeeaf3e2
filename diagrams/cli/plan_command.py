"""The ``redundant-arm plan`` subcommand: T and ω of one move by the paper's procedure.

::

    redundant-arm plan --start X Y Z --goal X Y Z [--payload KG] [--torque-fraction F]
                       [--tip-speed V] [--tolerance R] [--bandwidth-factor C] [--max-omega W]
                       [--scenario S] [--allow-long] [--json]

It prints the plan (T, ω, the rule that bound T), the peak torque the model
predicted for the final T and the peak of the verifying simulation, and every
iteration.  See :mod:`diagrams.studies.move_planning` for the rules.  Bad input raises
``ValueError`` with one line, reported by ``diagrams.cli.main`` with exit
status 2.
"""

from __future__ import annotations

import json

from diagrams.arm.parameters import EFFORT_LIMIT_NM, MAX_PAYLOAD_KG
from diagrams.cli.arguments import finite
from diagrams.studies.move_planning import (
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_TIP_SPEED_M_S,
    DEFAULT_TOLERANCE,
    DEFAULT_TORQUE_FRACTION,
)
from diagrams.config.scenario import OMEGA_RANGE_RAD_S

__all__ = ["cmd_plan", "register"]


def cmd_plan(args) -> int:
    """Plan the move and print it (a table, or JSON with ``--json``)."""
    from diagrams.studies.move_planning import plan_move
    from diagrams.config.scenario import load_scenario

    name, base = load_scenario(args.scenario) if args.scenario else ("default", None)
    plan = plan_move(
        args.start,
        args.goal,
        payload_mass_kg=args.payload,
        torque_fraction=args.torque_fraction,
        tip_speed_m_s=args.tip_speed,
        base=base,
        tolerance=args.tolerance,
        max_iterations=args.max_iterations,
        bandwidth_factor=args.bandwidth_factor,
        max_omega_rad_s=args.max_omega,
        allow_long=args.allow_long,
    )
    out = {"base_scenario": name, **plan.as_dict()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"move {plan.start} → {plan.goal} m ({plan.distance_m:.4g} m), payload {plan.payload_mass_kg:g} kg (modelled), "
        f"base scenario {name}"
    )
    print(f"  {'duration T (s)':38s} {plan.duration_s:10.4f}   bound by: {plan.binding_rule}")
    print(f"  {'pole frequency ω (rad/s)':38s} {plan.omega_rad_s:10.4f}   = {plan.bandwidth_factor:g} · 2π·4/T")
    print(
        f"  {'target peak torque (Nm)':38s} {plan.target_peak_torque_Nm:10.4f}   "
        f"= {plan.torque_fraction:g} × {EFFORT_LIMIT_NM:g} Nm, tolerance {plan.tolerance:.1%}"
    )
    print(f"  {'predicted peak torque (Nm)':38s} {plan.predicted_peak_torque_Nm:10.4f}   (before the verifying simulation)")
    print(f"  {'simulated peak torque (Nm)':38s} {plan.peak_torque_Nm:10.4f}   (verifying simulation, {plan.scenario.sim_time:g} s)")
    print(
        f"  {'tip speed, average / peak (m/s)':38s} {plan.average_tip_speed_m_s:10.4f} {plan.peak_tip_speed_m_s:8.4f}   "
        f"limit {plan.tip_speed_m_s:g} on the peak"
    )
    bounds = ", ".join(f"{k.replace('_', ' ')} {v:.4g} s" for k, v in plan.lower_bounds_s.items())
    print(f"  {'lower bounds on T':38s} {bounds}")
    print(f"  iterations: {plan.iterations}")
    print(f"    {'#':>2s} {'T (s)':>10s} {'ω (rad/s)':>10s} {'predicted (Nm)':>15s} {'simulated (Nm)':>15s}  predicted by")
    for i, h in enumerate(plan.history, 1):
        print(
            f"    {i:2d} {h.duration_s:10.4f} {h.omega_rad_s:10.4f} {h.predicted_peak_torque_Nm:15.4f} "
            f"{h.peak_torque_Nm:15.4f}  {h.predicted_by}"
        )
    return 0


def register(subparsers) -> None:
    """Add the ``plan`` subcommand to the main parser's subparsers."""
    p = subparsers.add_parser("plan", help="T and ω of one move by the paper's procedure (eq. 16 iterated, 4/T Hz rule)")
    p.add_argument("--start", nargs=3, type=finite("start coordinate", -1e3, 1e3, "m"), required=True, metavar=("X", "Y", "Z"), help="tip start (m)")
    p.add_argument("--goal", nargs=3, type=finite("goal coordinate", -1e3, 1e3, "m"), required=True, metavar=("X", "Y", "Z"), help="tip goal (m)")
    p.add_argument("--payload", type=finite("--payload", 0.0, MAX_PAYLOAD_KG, "kg"), default=0.0, metavar="KG", help="payload held (kg), in [0, 100], default 0")
    p.add_argument(
        "--torque-fraction",
        type=finite("--torque-fraction", 0.0, 1.0, "of 200 Nm"),
        default=DEFAULT_TORQUE_FRACTION,
        metavar="F",
        help=f"target peak torque as a fraction of 200 Nm, in (0, 1], default {DEFAULT_TORQUE_FRACTION:g} (the paper's 3 Nm)",
    )
    p.add_argument(
        "--tip-speed",
        type=finite("--tip-speed", 0.0, 1e3, "m/s"),
        default=DEFAULT_TIP_SPEED_M_S,
        metavar="V",
        help=f"largest (peak) tip speed (m/s), > 0, default {DEFAULT_TIP_SPEED_M_S:g}",
    )
    p.add_argument("--tolerance", type=finite("--tolerance", 1e-4, 0.5), default=DEFAULT_TOLERANCE, metavar="R", help=f"relative tolerance on the simulated peak, default {DEFAULT_TOLERANCE:g}")
    p.add_argument("--max-iterations", type=int, default=DEFAULT_MAX_ITERATIONS, metavar="N", help=f"most simulations, in [1, 50], default {DEFAULT_MAX_ITERATIONS}")
    p.add_argument("--bandwidth-factor", type=finite("--bandwidth-factor", 0.1, 10.0), default=1.0, metavar="C", help="ω = C · 2π·4/T; default 1 (the 4/T Hz rule), the paper's 2.4 rad/s at 10 s is 0.955")
    p.add_argument(
        "--max-omega",
        type=finite("--max-omega", *OMEGA_RANGE_RAD_S, "rad/s"),
        default=OMEGA_RANGE_RAD_S[1],
        metavar="W",
        help=f"highest pole frequency allowed (rad/s), default {OMEGA_RANGE_RAD_S[1]:g}",
    )
    p.add_argument("--scenario", help="base scenario for everything but the move (branch, gains, integrator); default the built-in defaults")
    p.add_argument("--allow-long", action="store_true", help="run the simulations even above the work bounds")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_plan)
