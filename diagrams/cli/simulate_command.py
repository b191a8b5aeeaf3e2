"""``redundant-arm simulate``: run a scenario, write summary.json, log.npz and the plots.

::

    redundant-arm simulate [--scenario S] [--set KEY=VALUE ...] [--output DIR] [--plots overview|all|none]
                           [--meshcat [--wait S]] [--html FILE] [--quiet] [--allow-long] [--allow-truncated]

The output folder is checked, locked and staged before any work and swapped in
whole at the end (:mod:`diagrams.outputs.output_dir`), so a refused, diverged
or interrupted (SIGINT, SIGTERM, SIGHUP) run writes nothing.  An ``--html``
file inside ``--output`` is written into the staged folder and arrives with it
(written there directly, the swap would replace it); one elsewhere is written
atomically in its own place.  Harm the run did (the arm inside an obstacle, a joint
past its limit) is a warning line on stderr and an entry
of ``warnings`` in ``summary.json`` (:func:`run_warnings`); the exit status
stays 0.  ``overview.png`` is drawn by a second
process (:mod:`diagrams.plots.plot_worker`) that :func:`diagrams.cli.main.main`
starts before this module is imported; this process draws only what that
worker did not.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from diagrams.arm.parameters import EFFORT_LIMIT_NM
from diagrams.cli.arguments import CliError, exit_status, plain
from diagrams.config.scenario import read_scenario_source
from diagrams.simulation.validation import scenario_from_yaml
from diagrams.outputs.output_dir import OutputDir, OutputPathError, atomic_write_text, check_output_file, check_output_path
from diagrams.outputs.provenance import provenance
from diagrams.plots import plot_worker
from diagrams.plots.plot_choice import wants_redundancy_plot
from diagrams.studies.tasks import run_task
from diagrams.simulation.preflight import check_work

__all__ = ["run", "run_warnings"]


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


def run_warnings(summary: dict) -> list:
    """What a finished run did that the user should hear about, one sentence each.

    Parameters
    ----------
    summary : dict
        The run's summary (``SimulationResult.summary()``): ``min_clearance_m``
        (None without obstacles) and ``max_joint_limit_violation_rad``.

    Returns
    -------
    list of str
        Empty for a clean run; else, in this order: the arm entered an
        obstacle (smallest clearance < 0 m; 0 is touching, not entering), a
        joint went past its limit (violation > 0 rad).  A saturated torque is
        not here: the summary's ``saturated`` and the table's own warning line
        report it.
    """
    out = []
    clearance = summary.get("min_clearance_m")
    if clearance is not None and clearance < 0.0:
        out.append(
            f"the arm entered an obstacle: its smallest clearance was {plain(clearance)} m "
            "(redundancy.scheme planned_orbit plans θ3 around obstacles)"
        )
    violation = summary.get("max_joint_limit_violation_rad") or 0.0
    if violation > 0.0:
        out.append(f"a joint went past its limit, by up to {plain(violation)} rad")
    return out


def _html_target(html, target):
    """Check ``--html`` before any work: a file inside ``target`` is checked by name only (it is staged)."""
    if html is None:
        return None
    final, root = Path(os.path.abspath(html)), Path(os.path.abspath(target))
    if final == root or root in final.parents:
        check_output_path(html, "--html")
        if final == root:
            raise OutputPathError(f"--html {html!r} is the --output folder itself; give a file path")
        if str(html).endswith(os.sep):
            raise OutputPathError(f"--html {html!r} names a folder; give a file path")
        return Path(html)
    return check_output_file(html, "--html")


def _title(name, scenario, overrides) -> str:
    head = name + (f" with {', '.join(overrides)}" if overrides else "")
    return f"{head}\n{_resolved_line(scenario)}"


def run(args) -> int:
    """Run ``simulate`` (``args`` as :func:`diagrams.cli.parser.build_parser` parses them).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status: 0, or 130 (SIGINT) / 128 + signum (SIGTERM, SIGHUP)
        when stopped after the files were complete.
    """
    # overview.png is drawn by a second process that imports matplotlib while this one
    # imports pydrake and simulates (diagrams.plots.plot_worker); started first.
    worker = getattr(args, "plot_worker", None)  # started by main() if the words asked for the overview
    if args.plots != "overview" and worker is not None:
        worker.close()
        worker = None
    elif args.plots == "overview" and worker is None:
        worker = plot_worker.OverviewWorker()
    try:
        return _simulate(args, worker)
    finally:
        if worker is not None:
            worker.close()


def _simulate(args, worker) -> int:
    source, text = read_scenario_source(args.scenario)
    overrides = list(args.set) + (["allow_truncated_run=true"] if args.allow_truncated else [])
    name, scenario = source.name, scenario_from_yaml(text, overrides, where=source.describe())  # the file is read once
    if args.wait is not None and not args.meshcat:
        raise CliError("--wait needs --meshcat")
    check_work(scenario, allow_long=args.allow_long)
    given = args.output if args.output is not None else str(Path("out") / name)  # "" is refused, not the default
    check_output_path(given, "--output")
    target = Path(given)
    html = _html_target(args.html, target)
    with OutputDir(given, "--output") as out:  # checked, locked and staged before any work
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
        result = run_task(scenario, progress=progress, meshcat=meshcat, chunks=10)  # a task's auto durations are planned first
        title = _title(name, scenario, args.set)
        if worker is not None:  # it draws while the files below are written
            worker.submit(result, out.path, title)
        summary = result.summary()
        harm = run_warnings(summary)
        record = {**summary, "warnings": harm, **provenance(scenario, source, overrides)}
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
            redundancy = args.plots != "all" and wants_redundancy_plot(scenario)  # θ3 against its band, clearance(t)
            if overview is None or redundancy or getattr(result, "contact_force_N", None) is not None:
                import matplotlib

                matplotlib.use("Agg")  # files only; no display needed
                from diagrams.plots import figures  # matplotlib: only when this process draws (seconds the worker saved)

                if args.plots == "all":
                    plots = figures.save_all(result, out.path, title=title, scenario=scenario)
                else:
                    plots = [overview if overview is not None else figures.save_overview(result, out.path, title=title)]
                    if redundancy:
                        plots.append(figures.save_redundancy(result, scenario, out.path, title=title))
                plots += figures.save_contact(result, out.path, title=title)  # contact.png, with a wall only
            else:
                plots = [overview]
        if html is not None:  # inside --output: into the staged folder, so that it arrives with it
            atomic_write_text(out.staged(html) or html, meshcat.StaticHtml())
        try:
            out.commit()
        except KeyboardInterrupt as exc:
            if not out.committed:
                raise
            print(f"redundant-arm simulate: {_what(exc)}; the results in {target} are complete", file=sys.stderr)
            return exit_status(exc)
    try:
        for line in harm:
            print(f"redundant-arm simulate: warning: {line}", file=sys.stderr, flush=True)
        return _report(args, summary, result, target, plots, html, meshcat)
    except KeyboardInterrupt as exc:
        print(f"redundant-arm simulate: {_what(exc)}; the results in {target} are complete", file=sys.stderr)
        return exit_status(exc)


def _what(exc) -> str:
    return getattr(exc, "what", "interrupted")


def _report(args, summary, result, target, plots, html, meshcat) -> int:
    """Print the summary of a run whose files are in place."""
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
