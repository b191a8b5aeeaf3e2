"""The ``orbit`` subcommand of ``redundant-arm``: the feasible orbit angles at a tip.

::

    redundant-arm orbit --tip X Y Z [--joint-limits LO1 HI1 LO2 HI2 LO3 HI3 LO4 HI4] [--json]

For each of the four IK branches (Fig. 2) it prints the feasible set of the
orbit angle θ3 as closed intervals in [−π, π] (rad), and the reason for each
bound: the orbit limit of Fig. 3 (D = 0), a named joint's limit, or the ±π cut
(an interval that crosses it is split there; see :mod:`diagrams.arm.feasibility`).
``--json`` prints::

    {"tip": [x, y, z],
     "joint_limits_rad": null | [[lo, hi], ...],
     "branches": [{"elbow": ±1, "shoulder": ±1, "intervals_rad": [[lo, hi], ...],
                   "bounds": [[reason_lo, reason_hi], ...], "theta4_rad": ..., "note": ...}, ...]}

An unreachable tip or bad limits raise ``ValueError`` with one line, which
``diagrams.cli.main`` reports with exit status 2.  Its options are in
:mod:`diagrams.cli.parser`.
"""

from __future__ import annotations

import json

import numpy as np

from diagrams.arm.feasibility import check_joint_limits, feasible_sets_all_branches
from diagrams.arm.parameters import JOINT_NAMES
from diagrams.cli.ik_command import check_tip

__all__ = ["run"]

_TEXT = {"orbit limit": "orbit limit (Fig. 3, D = 0)", "wrap": "±π cut (continues across)"}


def _limits_from_args(values):
    if values is None:
        return None
    n = len(JOINT_NAMES)
    if len(values) != 2 * n:
        raise ValueError(
            f"--joint-limits needs {2 * n} numbers (LO HI for each of {', '.join(JOINT_NAMES)}, rad), "
            f"got {len(values)}: {list(values)}"
        )
    return check_joint_limits(np.reshape(values, (n, 2)), "--joint-limits")


def run(args) -> int:
    """Run ``orbit``: print the feasible orbit-angle intervals and their bounds, per branch.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status, 0.
    """
    p = check_tip(args.tip)  # an unreachable tip: one line naming its distance and the reachable range
    limits = _limits_from_args(args.joint_limits)
    sets = feasible_sets_all_branches(p, limits)
    out = {
        "tip": p.tolist(),
        "joint_limits_rad": None if limits is None else limits.tolist(),
        "branches": [s.as_dict() for s in sets.values()],
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    lim_text = "none (the paper's case)" if limits is None else ", ".join(
        f"{name} [{lo:g}, {hi:g}]" for name, (lo, hi) in zip(JOINT_NAMES, limits)
    )
    print(f"tip {p.tolist()} m; joint limits (rad, mod 2π): {lim_text}")
    for s in sets.values():
        head = f"  elbow {s.elbow:+d}, shoulder {s.shoulder:+d} (θ4 = {s.theta4_rad:+.6f} rad):"
        if s.empty:
            print(f"{head} no feasible orbit angle: {s.note}")
            continue
        print(f"{head} {len(s.intervals)} interval(s), {s.measure_rad():.6f} rad in all")
        for (lo, hi), (rl, rh) in zip(s.intervals, s.reasons):
            print(f"    [{lo:+.9f}, {hi:+.9f}] rad   lower end: {_TEXT.get(rl, rl)};  upper end: {_TEXT.get(rh, rh)}")
    return 0
