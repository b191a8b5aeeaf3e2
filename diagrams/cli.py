"""The ``redundant-arm`` command line.

Subcommands print readable tables, and machine-readable JSON with ``--json``.
Bad input exits with status 2 and a one-line error, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from diagrams import kinematics as kin


class CliError(Exception):
    """A bad argument: reported in one line, exit status 2."""


def _finite(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return value

    return parse


def _sign(text):
    if text not in ("+1", "1", "-1"):
        raise argparse.ArgumentTypeError(f"must be +1 or -1, got {text!r}")
    return int(text)


# --------------------------------------------------------------------------- #
# ik
# --------------------------------------------------------------------------- #
def cmd_ik(args) -> int:
    p = np.array(args.tip)
    limits = kin.orbit_angle_limits(p)
    sols = kin.all_solutions(p, args.orbit_angle)
    rows = []
    for b, q in sols.items():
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
        "orbit_angle_rad": args.orbit_angle,
        "complete_orbit": bool(limits.full_circle),
        "feasible_orbit_intervals_rad": limits.intervals(),
        "solutions": rows,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"tip {p.tolist()} m, orbit angle θ3 = {args.orbit_angle:g} rad")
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


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="redundant-arm",
        description="NASA 7-DOF redundant arm: kinematics, modal control and the paper's simulations.",
    )
    sub = ap.add_subparsers(dest="command", required=True)

    ik = sub.add_parser("ik", help="the four closed-form IK branches of Fig. 2 at a tip position")
    ik.add_argument("--tip", nargs=3, type=_finite("tip coordinate"), metavar=("X", "Y", "Z"), default=[-0.8, 1.0, 0.6])
    ik.add_argument("--orbit-angle", type=_finite("orbit angle"), default=0.0, help="θ3 (rad), default 0")
    ik.add_argument("--json", action="store_true", help="machine-readable output")
    ik.set_defaults(func=cmd_ik)
    return ap


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ValueError) as exc:  # UnreachableError and OrbitLimitError are ValueErrors
        print(f"redundant-arm {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
