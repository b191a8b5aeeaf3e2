"""Property-based fuzz of the command line (issue 24, "Beyond the cases").

Random scenario files and ``--set`` overrides (every field of the schema,
valid values near the defaults, wrong types, extreme floats, odd strings,
unknown and duplicate keys) and random arguments for every subcommand (read
from the parser) must give either one clean refusal (exit 2, one line on
stderr, no traceback, nothing written) or a run that finishes (exit 0, or 3
for a diverged run, with its one line) within the work bounds.  Never a
traceback, a hang or memory without bound.  The harness is
``tests/fuzz_strategies.py``.

Bounded: the command line runs in this process (``diagrams.cli.main.main``),
in a scratch folder, with ``--no-plots`` and short simulated times; the
preflight's bounds are lowered (:data:`FUZZ_MAX_STEPS`), so that every run the
preflight lets through takes seconds, while huge values (``sim_time_s: 1e9``)
are still drawn and must be refused; a run that has used
``fuzz_strategies.HANG_S`` of CPU time (``FUZZ_HANG_S``, 40 s) is stopped and
reported as a hang.  ``FUZZ_REPORT=FILE`` records every failure in FILE (JSON
lines) instead of failing, for a local search of all the kinds at once.  Each test draws
:data:`EXAMPLES` examples (``HYPOTHESIS_MAX=500`` for a longer local search;
``HYPOTHESIS_PROFILE=dev`` to draw them at random, the default ``ci`` profile
draws the same ones every time).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import fuzz_strategies as fz

pytestmark = pytest.mark.xdist_group("tests/cli/test_fuzz.py")  # one worker: one in-process Dask cluster

#: The preflight's step and log-sample bounds during the fuzz (the shipped ones allow minutes).
FUZZ_MAX_STEPS = 10_000
#: Examples per test (HYPOTHESIS_MAX overrides, for a longer local search).
EXAMPLES = int(os.environ.get("HYPOTHESIS_MAX", "0")) or None
SHIPPED = ("fig4", "fig5", "payload_T10", "fig6", "pick_and_place", "full_move_and_turn", "fig4_obstacle")
#: Short simulated times for the runs that start (s).
SHORT_S = (0.05, 0.1, 0.2)


#: FUZZ_REPORT=FILE: append every failure to FILE (JSON lines) and fail no test (a local search).
REPORT = os.environ.get("FUZZ_REPORT")
#: Shrink a failing example (minutes for a slow command) only in a local search, or when asked.
SHRINK = bool(EXAMPLES) or os.environ.get("FUZZ_SHRINK") == "1"


def fuzz_settings(n):
    """Hypothesis settings of ``n`` examples (or ``EXAMPLES``), no deadline (the watchdog bounds a run)."""
    return settings(
        max_examples=EXAMPLES or n,
        deadline=None,
        phases=[p for p in Phase if SHRINK or p not in (Phase.shrink, Phase.explain)],
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much, HealthCheck.data_too_large],
    )


@pytest.fixture(scope="module", autouse=True)
def bounded():
    """Lower the preflight's bounds for the whole module."""
    import diagrams.simulation.preflight as preflight

    mp = pytest.MonkeyPatch()
    mp.setattr(preflight, "MAX_STEPS", FUZZ_MAX_STEPS)
    mp.setattr(preflight, "MAX_LOG_SAMPLES", FUZZ_MAX_STEPS)
    yield
    mp.undo()


@pytest.fixture(scope="module")
def cluster():
    """One in-process Dask cluster (a thread), which every ``sweep`` connects to instead of starting its own.

    Only the sweep tests ask for it, and they run last: the cluster's event-loop
    thread may run the garbage collector, and Drake aborts the process when an
    object of its Meshcat (``teleop``, ``--html``) is destroyed outside the thread
    that made it.
    """
    from distributed import Client, LocalCluster

    import diagrams.studies.sweeps as sweeps

    local = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None)
    mp = pytest.MonkeyPatch()
    mp.setattr(sweeps, "_connect", lambda workers, scheduler: (Client(local), None))
    yield local
    mp.undo()
    local.close()


class Scratch:
    """A scratch root with the working directory two levels down (so '..' and '../..' stay inside)."""

    def __init__(self):
        self.root = Path(tempfile.mkdtemp(prefix="fuzz-"))
        self.cwd = self.root / "a" / "b" / "cwd"
        self.cwd.mkdir(parents=True)
        (self.cwd / "existing.txt").write_text("x\n")
        self.files = {}  # what the example wrote, for the report

    def write(self, name, text):
        self.files[name] = text if isinstance(text, str) else repr(text)
        path = self.cwd / name
        path.write_bytes(text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text)
        return name

    def run(self, argv):
        o = fz.run_cli(argv, self.root, self.cwd)
        bad = fz.violations(o)
        if bad and REPORT:  # a local search: record every failure, fail none
            with open(REPORT, "a") as f:
                f.write(json.dumps({"argv": o.argv, "files": {k: v[:3000] for k, v in self.files.items()}, "violations": bad, "stderr": o.err[-2000:], "tb": o.tb[-1500:]}) + "\n")
            return o
        assert not bad, fz.describe(o)
        return o

    def close(self):
        shutil.rmtree(self.root, ignore_errors=True)


@pytest.fixture
def scratch():
    s = Scratch()
    yield s
    s.close()


def fresh(scratch_fixture):
    """A new scratch for each example (hypothesis calls the test body many times per fixture)."""
    scratch_fixture.close()
    scratch_fixture.__init__()
    return scratch_fixture


# --------------------------------------------------------------------------- #
# The scenario schema
# --------------------------------------------------------------------------- #
FIELDS = None


def fields():
    global FIELDS
    if FIELDS is None:
        FIELDS = fz.scenario_fields()
    return FIELDS


@st.composite
def mutations(draw, max_size=4):
    """[(dotted path, value)]: fields of the schema, unknown fields and indexed paths, each with a value."""
    out = []
    for _ in range(draw(st.integers(0, max_size))):
        kind = draw(st.sampled_from(["field"] * 8 + ["unknown", "indexed"]))
        if kind == "field":
            path, tp, default = draw(st.sampled_from(fields()))
            out.append((path, draw(fz.field_value(path, tp, default))))
        elif kind == "unknown":
            prefix = draw(st.sampled_from(["", "gain_update.", "simulator.", "redundancy.", "wall.", "motor.dc."]))
            out.append((prefix + draw(st.sampled_from(["nosuch", "Omega_rad_s", "sim_time", "x" * 300, "é"])), 1.0))
        else:
            path = draw(st.sampled_from(["goal[2]", "start[0]", "modal_poles[0].zeta", "task[0].goal", "goal[9]", "goal[-1]"]))
            out.append((path, draw(st.one_of(st.floats(-2, 2), fz.extreme_numbers(), fz.wrong_types()))))
    return out


def set_nested(data, path, value):
    node = data
    parts = path.split(".")
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[parts[-1]] = value


def base_data(name):
    from diagrams.config.scenario import read_scenario_source

    _, text = read_scenario_source(name)
    return yaml.safe_load(text) or {}


@st.composite
def scenario_case(draw):
    """(scenario argument, --set words, file text or None): a shipped or file scenario with changes."""
    base = draw(st.sampled_from(SHIPPED[:4] * 3 + SHIPPED[4:]))
    muts = draw(mutations())
    if draw(st.integers(0, 4)) == 0:  # a wall or an obstacle on or near the path (contact, clearance)
        data0 = base_data(base)
        a, b = data0.get("start", [-0.8, 1.0, 0.6]), data0.get("goal", [0.6, 1.2, -0.8])
        t = draw(st.sampled_from([0.0, 0.0, 0.5, 1.0, 1.2, -0.1]))
        point = [x + t * (y - x) + draw(st.sampled_from([0.0, 0.0, 0.01, -0.3])) for x, y in zip(a, b)]
        if draw(st.booleans()):
            normal = draw(st.sampled_from([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [y - x for x, y in zip(a, b)], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1e-300, 0.0, 0.0]]))
            wall = {"point": point, "normal": normal}
            if draw(st.booleans()):
                wall["stiffness_N_m"] = draw(st.sampled_from([1e3, 1e5, 1e7, 1e9]))
            muts.append(("wall", wall))
        else:
            muts.append(("obstacles", [{"sphere": {"center": point, "radius": draw(st.sampled_from([0.05, 0.2, 0.5, 1e-9, 10.0]))}}]))
    short = draw(st.sampled_from(SHORT_S))
    task = base == "pick_and_place"
    bounded_time = [] if task else [("sim_time_s", short), ("allow_truncated_run", True)]
    in_file = draw(st.booleans())
    if not in_file:
        sets = [f"{k}={fz.yaml_flow(v)}" for k, v in bounded_time + muts]
        if draw(st.integers(0, 9)) == 0:  # a malformed override
            sets.append(draw(st.sampled_from(["=1", "omega_rad_s", "a..b=1", "omega_rad_s=[1,", ".x=1", "omega_rad_s= "])))
        return base, sets, None
    data = base_data(base)
    for k, v in bounded_time + muts:
        set_nested(data, k, v)
    text = fz.yaml_block(data)
    trouble = draw(st.integers(0, 9))
    if trouble == 0 and data:  # a duplicate key
        key = draw(st.sampled_from(sorted(data)))
        text += f"{key}: {fz.yaml_flow(data[key])}\n"
    elif trouble == 1:  # odd text appended
        text += draw(st.sampled_from(["\x00", ": :\n", "- 1\n", "\t x: 1\n", "? [a]\n: 1\n", "&a x: *a\n", "!!python/object:os.system {}\n"]))
    return "scen.yaml", [], text


@fuzz_settings(40)
@given(case=scenario_case(), command=st.sampled_from(["simulate"] * 6 + ["payload-scaling", "plan"]), data=st.data())
def test_scenario_fuzz_is_refused_in_one_line_or_runs(scratch, case, command, data):
    """A scenario with random changes: one clean refusal, or a run that finishes within the bounds."""
    s = fresh(scratch)
    name, sets, text = case
    if text is not None:
        s.write(name, text)
    if command == "simulate":
        argv = ["simulate", "--scenario", name, *[w for kv in sets for w in ("--set", kv)], "--output", "out", "--quiet", "--no-plots"]
    elif command == "payload-scaling":
        if text is None:  # it takes no --set: the changes go into a file
            s.write("scen.yaml", fz.yaml_block(_merged(name, sets)))
            name = "scen.yaml"
        argv = ["payload-scaling", "--scenario", name, "--payload", data.draw(st.sampled_from(["1", "50", "100", "0", "101", "nan"]))]
    else:
        if text is None:
            s.write("scen.yaml", fz.yaml_block(_merged(name, sets)))
            name = "scen.yaml"
        argv = ["plan", "--start", "-0.8", "1", "0.6", "--goal", "0.6", "1.2", "-0.8", "--max-iterations", "1", "--scenario", name]
    s.run(argv)


def _merged(name, sets):
    data = base_data(name)
    for kv in sets:
        k, _, v = kv.partition("=")
        try:
            set_nested(data, k, yaml.safe_load(v) if v.strip() else None)
        except Exception:  # a malformed override: left out of the file
            pass
    return data


@fuzz_settings(25)
@given(
    text=st.one_of(
        st.text(max_size=200),
        st.binary(max_size=100).map(lambda b: b.decode("latin-1")),
        st.sampled_from(fz.ODD_STRINGS),
        st.recursive(st.one_of(st.none(), st.floats(), st.integers(), st.text(max_size=5)), lambda i: st.lists(i, max_size=3) | st.dictionaries(st.text(max_size=5), i, max_size=3), max_leaves=10).map(
            lambda v: fz.yaml_block(v) if isinstance(v, dict) else fz.yaml_flow(v)
        ),
        st.sampled_from(["description: " + "x" * 100000 + "\n", "a: &x [*x]\n", "[" * 200 + "]" * 200, "a: {" * 100 + "}" * 100, "---\n---\n", "%YAML 1.2\n---\n{}"]),
    )
)
def test_raw_scenario_text_is_refused_in_one_line_or_runs(scratch, text):
    """Any text as a scenario file: never a traceback."""
    s = fresh(scratch)
    s.write("raw.yaml", text)
    s.run(["simulate", "--scenario", "raw.yaml", "--set", "sim_time_s=0.05", "--set", "allow_truncated_run=true", "--output", "out", "--quiet", "--no-plots"])


# --------------------------------------------------------------------------- #
# Every subcommand's arguments
# --------------------------------------------------------------------------- #
OPTIONS = fz.subcommand_options()

#: Plausible ranges of the float options, by dest, so that some runs start.
FLOAT_HINTS = {
    "tip": (-2.2, 2.2), "orbit_angle": (-7.0, 7.0), "rpy": (-4.0, 4.0), "q": (-4.0, 4.0), "omega": (0.0, 30.0),
    "zeta": (0.0, 3.0), "modal_poles": (0.0, 10.0), "payload": (0.0, 120.0), "joint_limits": (-4.0, 4.0),
    "duration": (0.0, 0.3), "wait": (0.0, 0.2), "start": (-1.5, 1.5), "goal": (-1.5, 1.5), "torque_fraction": (0.0, 1.0),
    "tip_speed": (0.0, 2.0), "tolerance": (1e-4, 0.5), "bandwidth_factor": (0.1, 10.0), "max_omega": (0.1, 30.0),
    "drive_bandwidth_hz": (0.0, 200.0), "delay_s": (0.0, 1.5), "rate_hz": (0.0, 2000.0), "pade_order": (0.0, 12.0),
}  # fmt: skip
#: Values beyond the plausible ranges that the margins, plan and ik commands have failed on (issue 24).
SPECIAL_POINTS = {"omega": {100.0, 1000.0}, "rate_hz": {1.0, 0.01, 1e6}, "delay_s": {1.0, 10.0}, "drive_bandwidth_hz": {0.001, 1e6}, "tip": {2.0000000001, 1e308}}
INT_HINTS = {"max_iterations": (1, 2), "workers": (1, 2)}
#: Columns of the sweep that sweep-plot reads (made by the ``sweep_dir`` fixture).
COLUMNS = ("omega_rad_s", "duration_s", "max_tip_error_m", "status", "max_abs_torque_Nm[0]", "peak_abs_torque_Nm", "run_id")
STR_HINTS = {
    "scenario": ("fig4", "fig6", "fig5", "nosuch", "scen.yaml", "missing.yaml", "./", "existing.txt", "sub/"),
    "output": ("o", "o/sub", ".", "..", "", "a" * 300, "x/" * 2000, "existing.txt", "existing.txt/o", "out"),
    "html": ("r.html", "o/r.html", ".", "", "existing.txt", "a" * 300 + ".html", "o"),
    "spec": ("spec.yaml", "badspec.yaml", "nosuch", "missing.yaml", ".", "existing.txt"),
    "dir": ("sweep", "nosuch", ".", "existing.txt", ""),
    "value": COLUMNS + ("nosuch", "max_abs_torque_Nm", ""),
    "heatmap": COLUMNS + ("nosuch",),
    "scatter": COLUMNS + ("nosuch",),
    "color": COLUMNS + ("nosuch",),
    "scheduler": ("tcp://127.0.0.1:1",),
    "set": ("omega_rad_s=3", "sim_time_s=1e9", "goal[2]=0.5", "nosuch=1", "=", "omega_rad_s=nan", "sim_time_s=0.1", "zeta=[1]"),
}  # fmt: skip


def word(kind, dest, choices, clean=False):
    """One command-line word for an option's value: plausible, or (unless ``clean``) junk half the time.

    Most examples are drawn clean, so that they get past the parser to the command's own
    checks and runs; the others mix junk (extreme and odd words) into the values.
    """
    junk = st.one_of(st.sampled_from(fz.EXTREME_WORDS), fz.odd_strings())
    if kind == "choice":
        good = st.sampled_from(list(choices))
    elif kind == "float":
        lo, hi = FLOAT_HINTS.get(dest, (-10.0, 10.0))
        # the range's own points and decades across it too: the interesting values are at its ends
        points = sorted({lo, hi, (lo + hi) / 2} | {10.0**k for k in range(-3, 7) if lo < 10.0**k < hi} | SPECIAL_POINTS.get(dest, set()))
        good = st.one_of(st.floats(lo, hi).map(repr), st.sampled_from(points).map(lambda x: f"{x:g}"))
    elif kind == "int":
        lo, hi = INT_HINTS.get(dest, (0, 5))
        good = st.one_of(st.integers(lo, hi).map(str), st.integers(lo, hi).map(str), st.sampled_from(["0", "-1", "51", "10" * 20, "1.5"]))
    elif kind == "sign":
        good = st.one_of(st.sampled_from(["1", "-1", "+1"]), st.sampled_from(["1", "-1", "0", "2", "-0", "1.0"]))
    else:
        hints = STR_HINTS.get(dest, ())
        good = st.sampled_from(hints) if hints else junk
    return good if clean else st.one_of(good, junk)


def _arity(nargs):
    if isinstance(nargs, int):
        return st.one_of(st.just(nargs), st.just(nargs), st.just(nargs), st.integers(0, nargs + 1))
    if nargs == "+":
        return st.integers(1, 9)
    if nargs == "*":
        return st.integers(0, 4)
    return st.one_of(st.just(1), st.just(1), st.just(1), st.just(1), st.just(0), st.just(2))


@st.composite
def subcommand_argv(draw, command):
    """Random argv for ``command``: its options (required ones mostly given), values and junk."""
    argv = [command]
    clean = draw(st.integers(0, 9)) < 6
    for opt in OPTIONS[command]:
        if opt.dest in ("meshcat",):  # a Meshcat server in this process, kept for --wait: left to test_main
            continue
        if opt.dest == "allow_long":  # lifts the work bounds, as asked: a long run is then no failure
            continue
        given = draw(st.integers(0, 9)) < (9 if opt.required else 4)
        if not given:
            continue
        if opt.kind == "flag":
            argv.append(draw(st.sampled_from(opt.flags)))
            continue
        n = opt.nargs if clean and isinstance(opt.nargs, int) else 1 if clean and opt.nargs is None else draw(_arity(opt.nargs))
        values = [draw(word(opt.kind, opt.dest, opt.choices, clean)) for _ in range(n)]
        if not opt.flags:
            argv.extend(values)
        elif n == 1 and draw(st.integers(0, 4)) == 0:
            argv.append(f"{opt.flags[-1]}={values[0]}")
        else:
            argv.extend([draw(st.sampled_from(opt.flags)), *values])
    if not clean and draw(st.integers(0, 4)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(st.sampled_from(["--nosuch", "-x", "--", "--json", "extra", "--set"])))
    return argv


def bounded_argv(argv):
    """``argv`` with what keeps a run short: short simulated times, no plots, a set ``teleop`` duration."""
    command = argv[0]
    if command == "simulate":
        return argv[:1] + ["--set", "sim_time_s=0.1", "--set", "allow_truncated_run=true"] + argv[1:] + ["--no-plots"]
    if command == "teleop" and "--duration" not in " ".join(argv):
        return argv + ["--duration", "0.1"]
    if command == "sweep" and "--scheduler" in argv and "--workers" not in argv:
        i = argv.index("--scheduler")
        return argv[:i] + argv[i + 2 :]
    return argv


SPEC = """\
description: fuzz
scenario: fig4
set: [sim_time_s=0.05, allow_truncated_run=true]
grid:
  omega_rad_s: [2.4, 3.0]
"""


def _prepare(s, command, sweep_dir):
    """The files the subcommand's arguments may name, in the scratch folder."""
    s.write("scen.yaml", "sim_time_s: 0.05\nallow_truncated_run: true\n")
    (s.cwd / "sub").mkdir()
    if command in ("sweep",):
        s.write("spec.yaml", SPEC)
        s.write("badspec.yaml", "grid: {omega_rad_s: 2.4}\n")
    if command == "sweep-plot":
        shutil.copytree(sweep_dir, s.cwd / "sweep")


@pytest.fixture(scope="module")
def sweep_dir(cluster, tmp_path_factory):
    """A finished two-run sweep, for ``sweep-plot``."""
    from distributed import Client

    from diagrams.studies.sweeps import run_sweep, spec_from_yaml

    out = tmp_path_factory.mktemp("sweep") / "sweep"
    with Client(cluster) as client:
        run_sweep(spec_from_yaml(SPEC), out, client=client)
    return out


#: Examples per subcommand: fewer for those whose runs cost seconds.
PER_COMMAND = {"teleop": 6, "sweep": 15, "sweep-plot": 15, "plan": 15, "payload-scaling": 15, "margins": 25, "simulate": 30}


#: The subcommands that need no Dask cluster, then those that do (see ``cluster``).
COMMANDS = sorted(set(OPTIONS) - {"sweep", "sweep-plot"}) + ["sweep", "sweep-plot"]


@pytest.mark.parametrize("command", COMMANDS)
def test_subcommand_arguments_are_refused_in_one_line_or_run(command, scratch, request):
    """Random arguments for each subcommand: one clean refusal, or a run that finishes within the bounds."""
    sweep_dir = request.getfixturevalue("sweep_dir") if command.startswith("sweep") else None

    @fuzz_settings(PER_COMMAND.get(command, 30))
    @given(argv=subcommand_argv(command))
    def check(argv):
        s = fresh(scratch)
        _prepare(s, command, sweep_dir)
        # the files it prepared are part of the "before": only what the run writes counts
        s.run(bounded_argv(argv))

    check()


# --------------------------------------------------------------------------- #
# Sweep specs
# --------------------------------------------------------------------------- #
@st.composite
def sweep_spec(draw):
    """Sweep spec text: the small spec with its fields changed, wrong types, huge sizes, duplicate keys."""
    spec = {"scenario": "fig4", "set": ["sim_time_s=0.05", "allow_truncated_run=true"], "grid": {"omega_rad_s": [2.4, 3.0]}}
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(["scenario", "set", "grid", "random", "description", "nosuch"]))
        if key == "grid":
            name = draw(st.sampled_from(["omega_rad_s", "goal[2]", "zeta", "duration_s", "nosuch", "modal_poles[0].zeta", "gain_update.period_s", "goal[9]"]))
            values = draw(st.one_of(st.lists(st.floats(0.1, 5), min_size=1, max_size=3), fz.wrong_types()))
            spec["grid"] = {**(spec.get("grid") or {}), name: values} if draw(st.booleans()) else {name: values}
            if draw(st.integers(0, 9)) == 0:  # 10^9 runs: refused before any work (issue 24)
                spec["grid"] = {"omega_rad_s": [2.4] * 1000, "zeta": [1.0] * 1000, "duration_s": [10.0] * 1000}
        elif key == "random":
            rnd = {}
            for sub in draw(st.lists(st.sampled_from(["n", "seed", "fields", "points", "resample_invalid", "nosuch"]), max_size=3)):
                if sub in ("n", "seed"):
                    rnd[sub] = draw(st.one_of(st.integers(0, 3), st.sampled_from([10**9, 10**30, -1, 1.5, "3"]), fz.wrong_types()))
                elif sub == "fields":
                    rnd[sub] = draw(st.one_of(st.just({"omega_rad_s": [1.0, 3.0]}), st.just({"omega_rad_s": [3.0, 1.0]}), st.just({"arm": [0, 1]}), fz.wrong_types()))
                elif sub == "points":
                    rnd[sub] = draw(st.one_of(st.just({"start": "complete_orbit"}), st.just({"goal": "nosuch"}), fz.wrong_types()))
                else:
                    rnd[sub] = draw(st.one_of(st.booleans(), fz.wrong_types()))
            spec["random"] = rnd
            if rnd.get("n") in range(1, 4):
                spec["grid"] = {}
        elif key == "set":
            spec["set"] = spec["set"] + draw(st.lists(st.sampled_from(list(STR_HINTS["set"])), max_size=2)) if draw(st.booleans()) else draw(fz.wrong_types())
        else:
            spec[key] = draw(st.one_of(fz.odd_strings(), fz.wrong_types(), st.sampled_from(["fig6", "scen.yaml", "nosuch"])))
    text = fz.yaml_block(spec)
    if draw(st.integers(0, 5)) == 0:
        text += "grid: {zeta: [1.0]}\n"  # a duplicate key
    return text


@fuzz_settings(20)
@given(text=sweep_spec(), resume=st.booleans())
def test_sweep_specs_are_refused_in_one_line_or_run(cluster, scratch, text, resume):
    """Random sweep specs: one clean refusal, or a sweep that finishes within the bounds."""
    s = fresh(scratch)
    s.write("scen.yaml", "sim_time_s: 0.05\nallow_truncated_run: true\n")
    s.write("spec.yaml", text)
    s.run(["sweep", "spec.yaml", "--output", "o", "--quiet"] + (["--resume"] if resume else []))


# --------------------------------------------------------------------------- #
# The harness itself: it must see each kind of failure it is there to see
# --------------------------------------------------------------------------- #
def test_the_harness_passes_a_clean_refusal_and_sees_each_kind_of_failure(scratch):
    """A refusal of one line passes; two lines, a write, a traceback, a warning or a hang do not."""
    o = fz.run_cli(["ik", "--tip", "x", "0", "0"], scratch.root, scratch.cwd)
    assert o.status == 2 and fz.violations(o) == [] and o.written == ()
    clean = fz.Outcome(["ik"], 2, "", "redundant-arm ik: error: no\n", allowed=("a/b/cwd",))
    assert fz.violations(clean) == []
    assert fz.violations(fz.Outcome(["ik"], 2, "", "x.py:1: RuntimeWarning: overflow\nredundant-arm ik: error: no\n"))
    assert fz.violations(fz.Outcome(["ik"], 2, "", "redundant-arm ik: error: no\n", written=("a/b/cwd/out",)))
    assert fz.violations(fz.Outcome(["ik"], 2, "", "redundant-arm ik: error: got np.float64(nan)\n"))
    assert fz.violations(fz.Outcome(["ik"], None, "", "", error="TypeError: boom"))
    assert fz.violations(fz.Outcome(["ik"], 1, "", ""))
    assert fz.violations(fz.Outcome(["ik"], 0, "", "", written=("a/x",), allowed=("a/b/cwd",)))
    assert fz.violations(fz.Outcome(["ik"], 0, "", "", written=("a/b/cwd/.o.tmp-1",), after=frozenset({"a/b/cwd/.o.tmp-1"}), allowed=("a/b/cwd",)))
    assert fz.violations(fz.Outcome(["ik"], 2, "", "redundant-arm ik: error: a \x85 b\n")) == []  # NEL is no line break
    # an exception escaping main is caught and named, not raised into the test
    import diagrams.cli.ik_command as ik_command

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ik_command, "run", lambda args: 1 / 0)
        o = fz.run_cli(["ik"], scratch.root, scratch.cwd)
    assert o.error == "ZeroDivisionError: division by zero" and fz.violations(o)
    # a run that keeps the CPU busy is stopped, and reported as a hang
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fz, "HANG_S", 0.5)

        def spin(args):
            while True:
                pass

        mp.setattr(ik_command, "run", spin)
        o = fz.run_cli(["ik"], scratch.root, scratch.cwd)
    assert o.stopped == "hang" and fz.violations(o)[0].startswith("hang")


# --------------------------------------------------------------------------- #
# The failures the fuzz found (minimal reproducers; they pass once fixed)
# --------------------------------------------------------------------------- #
HUGE_GRID = 'scenario: fig4\nset: [sim_time_s=0.05, allow_truncated_run=true]\ngrid: {omega_rad_s: %s, zeta: %s, duration_s: %s}\n' % (
    [2.4] * 1000, [1.0] * 1000, [10.0] * 1000,
)
FOUND = [
    # (argv, {file: text}, needs the sweep): found by the searches above on today's code
    (["simulate", "--scenario", "raw.yaml", "--no-plots"], {"raw.yaml": "a: &x [*x]\n"}, False),  # RecursionError, config/scenario.py
    (["payload-scaling", "--scenario", "9" * 300, "--payload", "1"], {}, False),  # OSError ENAMETOOLONG, config/scenario.py
    (["simulate", "--set", "sim_time_s=0.05", "--set", "allow_truncated_run=true", "--no-plots", "--output", "a" * 300], {}, False),  # outputs
    (["simulate", "--set", "sim_time_s=0.05", "--set", "allow_truncated_run=true", "--no-plots", "--output", "."], {}, False),  # EBUSY, outputs
    (["ik", "--tip", "0.1", "1.8", "1e308"], {}, False),  # a RuntimeWarning before the error line
    (["orbit", "--tip", "0.01", "1e308", "-2.2"], {}, False),  # the same
    (["margins", "--omega", "100", "--rate-hz", "1"], {}, False),  # TypeError, cli/analysis_commands.py
    (["sweep-plot", "sweep", "--scatter", "nosuch"], {}, True),  # refused after making sweep/plots
    (["sweep-plot", "a" * 300], {}, True),  # OSError ENAMETOOLONG, studies/sweeps.py
    (["sweep", "spec.yaml", "--output", "o"], {"spec.yaml": f"scenario: {'a' * 300}\n"}, True),  # OSError, config/scenario.py
    (["sweep", "spec.yaml", "--output", "x/" * 2000], {"spec.yaml": SPEC}, True),  # RecursionError in mkdir, studies/sweeps.py
    (["sweep", "spec.yaml", "--output", "o", "--quiet"], {"spec.yaml": HUGE_GRID}, True),  # 10^9 runs: memory without bound
]


@pytest.mark.parametrize("argv, files, sweep", FOUND, ids=lambda v: None if isinstance(v, list) else "")
def test_what_the_fuzz_found_is_refused_in_one_line_or_runs(argv, files, sweep, scratch, request):
    """Each failure the fuzz found, as a fixed case: one clean refusal, or a run that finishes."""
    if sweep:
        shutil.copytree(request.getfixturevalue("sweep_dir"), scratch.cwd / "sweep")
    for name, text in files.items():
        scratch.write(name, text)
    scratch.run(argv)
