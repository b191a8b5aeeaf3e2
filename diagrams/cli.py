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
from diagrams.arm import EFFORT_LIMIT_NM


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


# --------------------------------------------------------------------------- #
# simulate
# --------------------------------------------------------------------------- #
def _progress_printer(stream):
    last = [-1]

    def report(fraction, t):
        pct = int(round(100 * fraction))
        if pct // 10 != last[0]:
            last[0] = pct // 10
            print(f"  simulating ... {pct:3d}%  (t = {t:6.2f} s)", file=stream, flush=True)

    return report


def cmd_simulate(args) -> int:
    from pathlib import Path

    from diagrams.scenario import load_scenario
    from diagrams.simulation import simulate

    name, scenario = load_scenario(args.scenario, args.set)
    out = Path(args.output) if args.output else Path("out") / name
    meshcat = None
    if args.meshcat or args.html:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    print(f"scenario {name}: {scenario.description or '(no description)'}")
    result = simulate(scenario, progress=None if args.quiet else _progress_printer(sys.stdout), meshcat=meshcat)
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    result.save_npz(out / "log.npz")
    import matplotlib

    matplotlib.use("Agg")  # files only; no display needed
    from diagrams.plots import save_all

    plots = save_all(result, out, title=f"{name}: {scenario.description}")
    if args.html:
        html = meshcat.StaticHtml()
        Path(args.html).parent.mkdir(parents=True, exist_ok=True)
        Path(args.html).write_text(html)
    _print_summary(summary)
    if result.saturated:
        print(
            f"  warning: the commanded torque exceeded the {EFFORT_LIMIT_NM:g} Nm effort limit; "
            "the plant applied the saturated torque"
        )
    print(f"wrote {out / 'summary.json'}, {out / 'log.npz'}, " + ", ".join(str(p) for p in plots))
    if args.html:
        print(f"wrote {args.html} (self-contained Meshcat replay)")
    if args.meshcat and sys.stdin.isatty():
        input(f"Meshcat is serving the recorded run at {meshcat.web_url()}; press Enter to exit. ")
    return 0


def _print_summary(s: dict) -> None:
    tau = s["max_abs_torque_Nm"]
    q = np.degrees(s["final_joint_angles_rad"])
    print(f"  {'peak |torque| (Nm), θ1..θ4':34s} " + " ".join(f"{x:8.3f}" for x in tau))
    print(f"  {'final joint angles (deg), θ1..θ4':34s} " + " ".join(f"{x:8.2f}" for x in q))
    print(f"  {'max tip tracking error (mm)':34s} {s['max_tip_error_m'] * 1e3:8.2f}")
    print(f"  {'final tip error (mm)':34s} {s['final_tip_error_m'] * 1e3:8.4f}")
    print(f"  {'gain updates':34s} {s['gain_updates']:8d}")
    print(f"  {'simulated / wall time (s)':34s} {s['sim_time_s']:8.2f} {s['wall_time_s']:8.2f}")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="redundant-arm",
        description="NASA 7-DOF redundant arm: kinematics, modal control and the paper's simulations.",
    )
    sub = ap.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run a scenario (default: the paper's Fig. 4) and write plots")
    sim.add_argument("--scenario", default="fig4", help="a named scenario (fig4, fig5, payload_T10, fig6) or a YAML file")
    sim.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a field; repeatable")
    sim.add_argument("--output", help="output directory (default ./out/<scenario>)")
    sim.add_argument("--meshcat", action="store_true", help="show the arm in Meshcat and print its URL")
    sim.add_argument("--html", metavar="FILE", help="write a self-contained Meshcat HTML replay of the run")
    sim.add_argument("--quiet", action="store_true", help="no progress lines")
    sim.set_defaults(func=cmd_simulate)

    ik = sub.add_parser("ik", help="the four closed-form IK branches of Fig. 2 at a tip position")
    ik.add_argument("--tip", nargs=3, type=_finite("tip coordinate"), metavar=("X", "Y", "Z"), default=[-0.8, 1.0, 0.6])
    ik.add_argument("--orbit-angle", type=_finite("orbit angle"), default=0.0, help="θ3 (rad), default 0")
    ik.add_argument("--json", action="store_true", help="machine-readable output")
    ik.set_defaults(func=cmd_ik)

    from diagrams.analysis_cli import register

    register(sub)  # poles, stiffness, payload-scaling
    __import__("diagrams.batch_cli").batch_cli.register(sub)  # sweep, sweep-plot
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
