"""The ``redundant-arm`` command line.

Subcommands print readable tables, and machine-readable JSON with ``--json``.

Exit statuses
-------------
0    success (also when stdout is a closed pipe, as in ``... | head``)
2    bad input, refused before any work: one line on stderr naming the value
     and the allowed range, no traceback, no file written
3    the simulation diverged: one line saying when, with a hint; no file written
130  interrupted (SIGINT, Ctrl-C): one line; no partial file, and a previous
     run's files in the output folder are left intact
"""

from __future__ import annotations

import argparse
import json
import sys

from diagrams.cli.arguments import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    ArgumentParser,
    CliError,
    UsageError,
    finite,
    one_line,
    wrap_angle,
    wrap_intervals,
)

# numpy and the kinematics are imported where they are used: this module is imported
# before anything else runs, and `simulate` starts its plot worker first
# (diagrams.plots.plot_worker), so what it imports here delays that worker.


# --------------------------------------------------------------------------- #
# ik
# --------------------------------------------------------------------------- #
def cmd_ik(args) -> int:
    if args.arm == "full":
        from diagrams.cli.full_ik_command import cmd_ik_full

        return cmd_ik_full(args)
    if args.rpy is not None:
        raise CliError(f"--rpy {' '.join(f'{a:g}' for a in args.rpy)} needs --arm full; the positioning arm places only the tip")
    import numpy as np

    from diagrams.arm import kinematics as kin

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


# --------------------------------------------------------------------------- #
# simulate
# --------------------------------------------------------------------------- #
def _progress_printer(stream):
    def report(fraction, t):
        print(f"  simulating ... {100 * fraction:5.1f}%  (t = {t:8.3f} s)", file=stream, flush=True)

    return report


def _resolved_line(scenario) -> str:
    """One line of the scenario as resolved (overrides applied)."""
    poles = (
        "poles " + ", ".join(f"({p.omega_rad_s:g}, {p.zeta:g})" for p in scenario.modal_poles)
        if scenario.modal_poles
        else f"ω = {scenario.omega_rad_s:g} rad/s, ζ = {scenario.zeta:g}"
    )
    r = scenario.redundancy
    scheme = f"θ3 = {r.orbit_angle_rad:g} rad" if r.scheme == "orbit_angle" else r.scheme.replace("_", "-")
    scheme += f" ({r.objective_name})" if r.scheme == "planned_orbit" else ""
    g = scenario.gain_update
    gains = {"periodic": f"gains every {g.period_s:g} s", "pitch_angle": f"gains every {g.threshold_deg:g}° of pitch"}.get(
        g.mode, "gains continuous"
    )
    payload = f", payload {scenario.payload_mass_kg:g} kg" if scenario.payload_mass_kg else ""
    if scenario.task:  # diagrams.planning.task_path: the durations (some maybe auto) and payloads are the segments'
        auto = sum(seg.duration_s is None for seg in scenario.task)
        if auto:
            poles = f"auto segments at the plan's ω, the others at {poles}" if auto < len(scenario.task) else "ω per segment from its plan"
        return f"task of {len(scenario.task)} segments ({auto} with duration auto), {poles}, {scheme}, {gains}"
    return f"T = {scenario.duration_s:g} s, simulated {scenario.sim_time:g} s, {poles}, {scheme}, {gains}{payload}"


def _title(name, scenario, overrides) -> str:
    head = name + (f" with {', '.join(overrides)}" if overrides else "")
    return f"{head}\n{_resolved_line(scenario)}"


def cmd_simulate(args) -> int:
    # overview.png is drawn by a second process that imports matplotlib while this one
    # imports pydrake and simulates (diagrams.plots.plot_worker); started first.
    worker = getattr(args, "plot_worker", None)  # started by main() if the words asked for the overview
    if args.plots != "overview" and worker is not None:
        worker.close()
        worker = None
    elif args.plots == "overview" and worker is None:
        from diagrams.plots.plot_worker import OverviewWorker

        worker = OverviewWorker()
    try:
        return _simulate(args, worker)
    finally:
        if worker is not None:
            worker.close()


def _simulate(args, worker) -> int:
    import dataclasses
    from pathlib import Path

    from diagrams.outputs.output_dir import OutputDir, atomic_write_text, check_output_file
    from diagrams.simulation.preflight import check_work
    from diagrams.outputs.provenance import provenance
    from diagrams.config.scenario import read_scenario_source, scenario_from_yaml
    from diagrams.simulation.diagram import simulate

    source, text = read_scenario_source(args.scenario)
    overrides = list(args.set) + (["allow_truncated_run=true"] if args.allow_truncated else [])
    name, scenario = source.name, scenario_from_yaml(text, overrides, where=source.describe())  # the file is read once
    if args.wait is not None and not args.meshcat:
        raise CliError("--wait needs --meshcat")
    check_work(scenario, allow_long=args.allow_long)
    html = check_output_file(args.html, "--html") if args.html else None
    target = Path(args.output) if args.output else Path("out") / name
    with OutputDir(target, "--output") as out:  # checked, locked and staged before any work
        meshcat = None
        if args.meshcat or args.html:
            from pydrake.geometry import StartMeshcat

            meshcat = StartMeshcat()
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
        print(f"scenario {name}: {scenario.description or '(no description)'}")
        print(f"  resolved: {_resolved_line(scenario)}" + (f"; overrides: {' '.join(args.set)}" if args.set else ""))
        progress = None if args.quiet else _progress_printer(sys.stderr)
        auto = sum(seg.duration_s is None for seg in scenario.task)
        if auto and progress is not None:  # diagrams.planning.task_path plans them before the run
            print(f"  planning {auto} auto duration(s), a few simulations each ...", file=sys.stderr, flush=True)
        if progress is not None:
            progress(0.0, 0.0)
        result = simulate(scenario, progress=progress, meshcat=meshcat, chunks=10)
        title = _title(name, scenario, args.set)
        if worker is not None:  # it draws while the files below are written
            worker.submit(result, out.path, title)
        summary = result.summary()
        record = {**summary, **provenance(scenario, source, overrides)}
        atomic_write_text(out.path / "summary.json", json.dumps(record, indent=2) + "\n")
        with open(out.path / "log.npz", "wb") as f:
            result.save_npz(f)
        plots = []
        if args.plots != "none":
            overview = None
            if worker is not None:
                overview, why = worker.wait()
                if overview is None:
                    print(f"redundant-arm simulate: the plot worker did not draw overview.png ({why}); drawing it here", file=sys.stderr)
            from diagrams.plots.plot_worker import wants_redundancy_plot  # (no matplotlib import)

            redundancy = args.plots != "all" and wants_redundancy_plot(scenario)  # θ3 against its band, clearance(t)
            if overview is None or redundancy or getattr(result, "contact_force_N", None) is not None:
                import matplotlib

                matplotlib.use("Agg")  # files only; no display needed
                from diagrams.plots.figures import save_all, save_contact, save_overview, save_redundancy

                if args.plots == "all":
                    plots = save_all(result, out.path, title=title, scenario=scenario)
                else:
                    plots = [overview if overview is not None else save_overview(result, out.path, title=title)]
                    if redundancy:
                        plots.append(save_redundancy(result, scenario, out.path, title=title))
                plots += save_contact(result, out.path, title=title)  # contact.png, with a wall only
            else:
                plots = [overview]
        if html is not None:
            atomic_write_text(html, meshcat.StaticHtml())
        try:
            out.commit()
        except KeyboardInterrupt:
            if not out.committed:
                raise
            print(f"redundant-arm simulate: interrupted; the results in {target} are complete", file=sys.stderr)
            return EXIT_INTERRUPTED
    try:
        return _report(args, summary, result, target, plots, html, meshcat)
    except KeyboardInterrupt:
        print(f"redundant-arm simulate: interrupted; the results in {target} are complete", file=sys.stderr)
        return EXIT_INTERRUPTED


def _report(args, summary, result, target, plots, html, meshcat) -> int:
    """Print the summary of a run whose files are in place."""
    from diagrams.arm.parameters import EFFORT_LIMIT_NM

    _print_summary(summary)
    if result.saturated:
        print(
            f"  warning: the commanded torque exceeded the {EFFORT_LIMIT_NM:g} Nm effort limit; "
            "the plant applied the saturated torque"
        )
    files = ["summary.json", "log.npz"] + [p.name for p in plots]
    print(f"wrote {', '.join(str(target / f) for f in files)}")
    if html is not None:
        print(f"wrote {html} (self-contained Meshcat replay)")
    if args.meshcat:
        _hold_meshcat(meshcat, args.wait)
    return 0


def _hold_meshcat(meshcat, wait_s) -> None:
    import time

    if wait_s is not None:
        print(f"Meshcat is serving the recorded run at {meshcat.web_url()} for {wait_s:g} s (Ctrl-C to stop)", flush=True)
        time.sleep(wait_s)
    elif sys.stdin is not None and sys.stdin.isatty():
        try:
            input(f"Meshcat is serving the recorded run at {meshcat.web_url()}; press Enter to exit. ")
        except EOFError:
            pass
    else:
        print(
            "Meshcat's server closes when this command ends (no terminal to wait on); "
            "pass --wait SECONDS to keep it open, or --html FILE for a replay that needs no server",
            flush=True,
        )


def _print_summary(s: dict) -> None:
    import numpy as np

    tau = s["max_abs_torque_Nm"]
    q = np.degrees(s["final_joint_angles_rad"])
    print(f"  {f'peak |torque| (Nm), θ1..θ{len(tau)}':34s} " + " ".join(f"{x:8.3f}" for x in tau))
    print(f"  {f'final joint angles (deg), θ1..θ{len(q)}':34s} " + " ".join(f"{x:8.2f}" for x in q))
    print(f"  {'max tip tracking error (mm)':34s} {s['max_tip_error_m'] * 1e3:8.2f}")
    print(f"  {'final tip error (mm)':34s} {s['final_tip_error_m'] * 1e3:8.4f}")
    if "max_orientation_error_rad" in s:  # the full arm (diagrams.simulation.seven_dof_diagram)
        print(f"  {'max orientation error (mrad)':34s} {s['max_orientation_error_rad'] * 1e3:8.2f}")
        print(f"  {'final orientation error (mrad)':34s} {s['final_orientation_error_rad'] * 1e3:8.4f}")
    print(f"  {'gain updates':34s} {s['gain_updates']:8d}")
    print(f"  {'max joint rate (rad/s)':34s} {s['max_joint_rate_rad_s']:8.4f}")
    print(f"  {'simulated / wall time (s)':34s} {s['sim_time_s']:8.2f} {s['wall_time_s']:8.2f}")


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(
        prog="redundant-arm",
        description="NASA 7-DOF redundant arm: kinematics, modal control and the paper's simulations.",
        epilog="Exit statuses: 0 success, 2 bad input (nothing written), 3 simulation diverged, 130 interrupted.",
    )
    sub = ap.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run a scenario (default: the paper's Fig. 4) and write plots")
    sim.add_argument(
        "--scenario",
        default="fig4",
        help="a shipped scenario (fig4, fig5, payload_T10, fig6, pick_and_place, full_move_and_turn) or a YAML file; an argument containing '/' "
        "or ending in .yaml/.yml is a file, any other a shipped name",
    )
    sim.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a field; repeatable")
    sim.add_argument("--output", help="output directory (default ./out/<scenario>)")
    sim.add_argument("--meshcat", action="store_true", help="show the arm in Meshcat and print its URL")
    sim.add_argument("--html", metavar="FILE", help="write a self-contained Meshcat HTML replay of the run")
    sim.add_argument("--quiet", action="store_true", help="no progress lines (errors are still reported)")
    sim.add_argument(
        "--plots",
        choices=("overview", "all", "none"),
        default="overview",
        help="overview.png (default), all four figures, or none",
    )
    sim.add_argument("--no-plots", dest="plots", action="store_const", const="none", help="same as --plots none")
    sim.add_argument("--allow-long", action="store_true", help="run even above the work bounds (see README, 'Work bounds')")
    sim.add_argument(
        "--allow-truncated", action="store_true", help="allow sim_time_s < duration_s (the run stops before the path ends)"
    )
    sim.add_argument(
        "--wait",
        type=finite("--wait", 0.0, 86400.0, "s"),
        metavar="SECONDS",
        help="with --meshcat: keep its server up this long after the run",
    )
    sim.set_defaults(func=cmd_simulate)

    ik = sub.add_parser("ik", help="the four closed-form IK branches of Fig. 2 at a tip position")
    ik.add_argument("--tip", nargs=3, type=finite("tip coordinate"), metavar=("X", "Y", "Z"), default=[-0.8, 1.0, 0.6])
    ik.add_argument("--orbit-angle", type=finite("orbit angle"), default=0.0, help="θ3 (rad), default 0; reported wrapped to (−π, π]")
    ik.add_argument("--arm", choices=("positioning", "full"), default="positioning", help="the paper's 4-DOF positioning arm (default) or the full 7-DOF arm, whose --tip is the tool frame")
    ik.add_argument("--rpy", nargs=3, type=finite("rpy angle"), metavar=("R", "P", "Y"), help="tool orientation as Drake's RollPitchYaw (rad), --arm full only; default 0 0 0")
    ik.add_argument("--json", action="store_true", help="machine-readable output")
    ik.set_defaults(func=cmd_ik)

    from diagrams.cli.analysis_commands import register

    register(sub)  # poles, stiffness, payload-scaling
    from diagrams.cli.orbit_command import register as register_orbit

    register_orbit(sub)  # orbit
    from diagrams.cli.teleop_command import register as register_teleop

    register_teleop(sub)  # teleop
    from diagrams.cli.plan_command import register as register_plan

    register_plan(sub)  # plan
    from diagrams.cli.sweep_commands import register as register_sweep

    register_sweep(sub)  # sweep, sweep-plot
    from diagrams.cli.margins_command import register as register_margins

    register_margins(sub)  # margins
    return ap


class _QuietPipe:
    """stdout that turns a closed pipe (``... | head``) into silence, so the
    command finishes its work and its files, and exits 0."""

    def __init__(self, stream):
        self._stream = stream
        self._broken = False

    def write(self, text):
        if not self._broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._broken = True
        return len(text)

    def flush(self):
        if not self._broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._broken = True

    def __getattr__(self, name):
        return getattr(self._stream, name)


class _project_warnings_to_stderr:
    """Print each distinct project warning (e.g. SingularPathWarning) once, as one line on stderr.

    Other warnings go to the handler that was installed before.
    """

    def __init__(self, command: str):
        self.command = command

    def __enter__(self):
        import warnings

        from diagrams.planning.resolved_rate import SingularPathWarning

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("always", SingularPathWarning)
        previous, seen = warnings.showwarning, set()

        def show(message, category, filename, lineno, file=None, line=None):
            if not issubclass(category, SingularPathWarning):
                return previous(message, category, filename, lineno, file, line)
            text = one_line(message)
            if text not in seen:
                seen.add(text)
                print(f"{self.command}: warning: {text}", file=sys.stderr, flush=True)

        warnings.showwarning = show
        return self

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


def run() -> None:
    """The ``redundant-arm`` program: :func:`main`, then exit with its status.

    Once the status is decided, a further Ctrl-C is ignored, so that a run that
    said "interrupted" (or finished) exits with that status rather than dying of a
    second SIGINT during the interpreter's shutdown.
    """
    import os
    import signal

    status = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if status == EXIT_INTERRUPTED:
        # Measured: about 1 interrupted run in 14 printed its line and then died of
        # SIGINT (status -2) in the interpreter's shutdown; with os._exit, 0 in 28.
        # The likely cause is CPython's "unhandled KeyboardInterrupt" flag, which a
        # Ctrl-C landing inside a C extension's PyRun_* call sets even when the
        # interrupt is then caught (seen set by PyRun_SimpleString).  The files are
        # final by now (outputs are swapped in atomically), so leave without the
        # interpreter's shutdown.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


def main(argv=None) -> int:
    """Run the command line; return the exit status (see the module docstring)."""

    if not isinstance(sys.stdout, _QuietPipe):
        sys.stdout = _QuietPipe(sys.stdout)
    command = "redundant-arm"
    sigint = _SigintSeen()
    early = None
    try:
        early = _early_plot_worker(sys.argv[1:] if argv is None else list(argv))
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except UsageError as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_BAD_INPUT
        command = f"redundant-arm {args.command}"
        args.plot_worker, early = early, None  # cmd_simulate owns it now
        with _project_warnings_to_stderr(command):
            return args.func(args)
    except KeyboardInterrupt:
        print(f"{command}: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ImportError:
        if not sigint.seen:
            raise
        # A Ctrl-C that lands while a C extension (pydrake) initialises comes out as an
        # ImportError ("initialization failed", "cannot import name ..."), not as a
        # KeyboardInterrupt; it is still the user's interrupt.
        print(f"{command}: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (CliError, ValueError) as exc:  # UnreachableError, OrbitLimitError, ScenarioError, OutputPathError
        print(f"{command}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:
        from diagrams.simulation.diagram import SimulationDiverged

        if not isinstance(exc, SimulationDiverged):
            raise
        print(
            f"{command}: error: {one_line(exc)}; nothing was written. Hint: lower omega_rad_s, or choose a "
            "smaller simulator.max_step_size, error control (simulator.use_error_control: true) or an implicit "
            "integrator (simulator.integration_scheme: radau3)",
            file=sys.stderr,
        )
        return EXIT_DIVERGED
    finally:
        sigint.restore()
        if early is not None:  # started, and no command took it (a usage error)
            early.close()
        try:
            sys.stdout.flush()
        except Exception:
            pass


class _SigintSeen:
    """Ctrl-C for :func:`main`: a KeyboardInterrupt, but never inside an import.

    A SIGINT that lands while a C extension initialises (pydrake's modules, for
    the first second of a run) is caught by the extension, logged with a stack
    ("Could not initialize pydrake: KeyboardInterrupt") and turned into an
    ImportError.  So while an import is running the interrupt is held, and
    raised as a KeyboardInterrupt at the first check (every 20 ms, SIGALRM)
    that finds no import running.  ``seen`` also lets main() call any
    ImportError after a SIGINT the interrupt it is.  Only in the main thread,
    only over Python's own handler, and restored on the way out.
    """

    _RECHECK_S = 0.02

    def __init__(self):
        import signal
        import threading

        self.seen, self._previous = False, None
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = (signal.signal(signal.SIGINT, self._handle), signal.signal(signal.SIGALRM, self._recheck))

    @staticmethod
    def _importing(frame) -> bool:
        while frame is not None:
            if frame.f_code.co_filename.startswith("<frozen importlib._bootstrap"):
                return True
            frame = frame.f_back
        return False

    def _handle(self, signum, frame):
        self.seen = True
        self._raise_unless_importing(frame)

    def _recheck(self, signum, frame):
        self._raise_unless_importing(frame)

    def _raise_unless_importing(self, frame):
        import signal

        if self._importing(frame):
            signal.setitimer(signal.ITIMER_REAL, self._RECHECK_S)  # held: look again soon
            return
        raise KeyboardInterrupt

    def restore(self) -> None:
        if self._previous is not None:
            import signal

            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGINT, self._previous[0])
            signal.signal(signal.SIGALRM, self._previous[1])
            self._previous = None


def _early_plot_worker(argv):
    """Start the overview.png worker before anything else, if ``argv`` looks like a plotting ``simulate``.

    A guess from the words alone, before argparse and before the imports that
    building the parser costs, so that the worker's matplotlib import overlaps
    as much of this process as it can (diagrams.plots.plot_worker).  A wrong
    guess only moves work: :func:`cmd_simulate` closes an unneeded worker, and
    starts one itself if none was started.
    """
    if not argv or argv[0] != "simulate":
        return None
    for word in argv[1:]:
        if word in ("-h", "--help") or word.startswith("--no-p") or word.startswith("--pl"):
            return None  # --no-plots, --plots VALUE, --plots=VALUE (or abbreviations): left to cmd_simulate
    from diagrams.plots.plot_worker import OverviewWorker

    return OverviewWorker()
