"""``redundant-arm ik``: the four closed-form IK branches of Fig. 2 at a tip position.

::

    redundant-arm ik [--tip X Y Z] [--orbit-angle A] [--json]
    redundant-arm ik --arm full [--tip X Y Z] [--rpy R P Y] [--orbit-angle A] [--json]

For the paper's positioning arm it prints each branch's joint angles, the
forward-kinematics check and the feasible orbit angles at the tip; ``--arm
full`` is the full 7-DOF arm's eight full-pose solutions
(:mod:`diagrams.cli.full_ik_command`, which needs pydrake).  An unreachable
tip raises ``ValueError`` with one line (exit status 2).
"""

from __future__ import annotations

import json

import numpy as np

from diagrams.arm import kinematics as kin
from diagrams.cli.arguments import CliError, wrap_angle, wrap_intervals

__all__ = ["run"]


def run(args) -> int:
    """Run ``ik`` (``args``: tip, orbit_angle, arm, rpy, json); ``--arm full`` is :mod:`diagrams.cli.full_ik_command`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    CliError
        ``--rpy`` without ``--arm full``.
    ValueError
        An unreachable tip (:class:`~diagrams.arm.kinematics.UnreachableError`).
    """
    if args.arm == "full":
        from diagrams.cli import full_ik_command  # pydrake's plant checks its solutions: only for --arm full

        return full_ik_command.run(args)
    if args.rpy is not None:
        raise CliError(f"--rpy {' '.join(f'{a:g}' for a in args.rpy)} needs --arm full; the positioning arm places only the tip")
    p = np.array(args.tip)
    theta3 = wrap_angle(args.orbit_angle)
    limits = kin.orbit_angle_limits(p)
    sols = kin.all_solutions(p, theta3)
    rows = []
    for b, q in sols.items():
        q = np.array([wrap_angle(a) for a in q])
        rows.append(
            {
                "elbow": b.elbow,
                "shoulder": b.shoulder,
                "q_rad": q.tolist(),
                "fk_error_m": float(np.linalg.norm(kin.forward_kinematics(q) - p)),
            }
        )
    out = {
        "tip_m": p.tolist(),
        "orbit_angle_rad": theta3,
        "complete_orbit": bool(limits.full_circle),
        "feasible_orbit_intervals_rad": wrap_intervals(limits.intervals()),
        "solutions": rows,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"tip {p.tolist()} m, orbit angle θ3 = {theta3:g} rad")
    print(f"  {limits.describe()}")
    print(f"  {'elbow':>5s} {'shoulder':>8s}   {'θ1':>8s} {'θ2':>8s} {'θ3':>8s} {'θ4':>8s} (deg)   |FK−p| (m)")
    for r in rows:
        deg = np.degrees(r["q_rad"])
        print(
            f"  {r['elbow']:+5d} {r['shoulder']:+8d}   "
            + " ".join(f"{d:8.3f}" for d in deg)
            + f"   {r['fk_error_m']:.1e}"
        )
    return 0
