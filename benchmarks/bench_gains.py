"""Benchmark: the cost of one gain update, four ways, and the throughput of the sweeps.

The paper's claim (eqs. 10–11): with all poles at one place the gains are the
mass matrix times a scalar, so updating them is nearly free once M is known.
Printed from one run on this machine, median of ``--repeats`` repeats of
``--number`` calls each, as times and as ratios to the fast path:

  1. equal-pole fast path, ω²M and 2ζωM (``diagrams.control.modal.equal_pole_gains``,
     with its input checks; and the bare two products),
  2. full modal eigendecomposition, S Kp Sᵀ and S Kr Sᵀ (``modal_gains``),
  3. Drake's ``CalcMassMatrix`` alone (positions changed every call, so
     nothing is cached),
  4. Drake's inverse dynamics, the C++ ``InverseDynamicsController``'s
     per-step cost: ``plant.CalcInverseDynamics`` (M v̇ + C v), and the IDC
     system's torque output evaluated with a new state each time.

Then the per-update totals as the GainUpdater computes them (M from Drake +
gains), and sweep throughput in configurations per second: closed-loop poles
(batched numpy, and one Drake ``Linearize`` + python-control per
configuration for comparison) and Cartesian stiffness with its ellipsoid.

Run:  python benchmarks/bench_gains.py [--repeats 7] [--number 2000] [--grid 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.controllers import InverseDynamicsController

from diagrams.control.modal import ModalPoles, equal_pole_gains, modal_gains
from diagrams.arm.model import make_plant


def per_call(fn, number, repeats):
    """Median over ``repeats`` of the mean time of ``number`` calls (s)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times))


def throughput(fn, n_configs, repeats):
    """Configurations per second of a batched call, median of ``repeats``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n_configs / float(np.median(times))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--number", type=int, default=2000, help="calls per repeat for the per-update timings")
    ap.add_argument("--grid", type=int, default=40, help="points per axis of the sweep grid")
    ap.add_argument("--drake-configs", type=int, default=100, help="configurations for the per-point Drake Linearize path")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)

    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    qs = rng.uniform(-np.pi, np.pi, (1024, 4))
    poles_equal = ModalPoles.equal(2.4, 1.0)
    poles_modal = ModalPoles((1.3, 2.4, 3.1, 4.7), (0.7, 0.8, 0.9, 1.0))
    w, z = 2.4, 1.0
    w2, two_zw = w * w, 2 * z * w
    plant.SetPositions(ctx, qs[0])
    M = plant.CalcMassMatrix(ctx)

    counter = [0]

    def next_q():
        counter[0] = (counter[0] + 1) % len(qs)
        return qs[counter[0]]

    def calc_mass_matrix():
        plant.SetPositions(ctx, next_q())
        return plant.CalcMassMatrix(ctx)

    forces = MultibodyForces(plant)
    vd = np.zeros(4)

    def inverse_dynamics():
        plant.SetPositions(ctx, next_q())
        return plant.CalcInverseDynamics(ctx, vd, forces)

    idc = InverseDynamicsController(plant, np.full(4, w2), np.zeros(4), np.full(4, two_zw), False)
    idc_ctx = idc.CreateDefaultContext()
    x_port = idc.get_input_port_estimated_state()
    idc.get_input_port_desired_state().FixValue(idc_ctx, np.zeros(8))
    xs = np.hstack([qs, rng.normal(0, 0.1, qs.shape)])
    out = idc.get_output_port_control()

    def idc_output():
        counter[0] = (counter[0] + 1) % len(qs)
        x_port.FixValue(idc_ctx, xs[counter[0]])
        return out.Eval(idc_ctx)

    def fix_value_only():  # the Python cost of changing the IDC's input, to subtract
        counter[0] = (counter[0] + 1) % len(qs)
        x_port.FixValue(idc_ctx, xs[counter[0]])

    n, r = args.number, args.repeats
    t = {
        "equal-pole fast path, equal_pole_gains(M) (with checks)": per_call(lambda: equal_pole_gains(M, w, z), n, r),
        "equal-pole fast path, bare ω²·M, 2ζω·M": per_call(lambda: (w2 * M, two_zw * M), n, r),
        "modal eigendecomposition, modal_gains(M)": per_call(lambda: modal_gains(M, poles_modal), n, r),
        "Drake CalcMassMatrix (SetPositions + Calc)": per_call(calc_mass_matrix, n, r),
        "Drake CalcInverseDynamics (SetPositions + Calc)": per_call(inverse_dynamics, n, r),
        "InverseDynamicsController output (FixValue + Eval)": per_call(idc_output, n, r),
        "  of which FixValue alone": per_call(fix_value_only, n, r),
    }
    fast = t["equal-pole fast path, equal_pole_gains(M) (with checks)"]
    bare = t["equal-pole fast path, bare ω²·M, 2ζω·M"]
    mm = t["Drake CalcMassMatrix (SetPositions + Calc)"]
    eig = t["modal eigendecomposition, modal_gains(M)"]
    idyn = t["Drake CalcInverseDynamics (SetPositions + Calc)"]
    print(f"Gain computation per update (median of {r} × {n} calls):")
    print(f"  {'':55s} {'µs/call':>9s} {'× fast path':>12s} {'× bare ω²M':>11s} {'× CalcMassMatrix':>17s}")
    for name, v in t.items():
        print(f"  {name:55s} {v * 1e6:9.2f} {v / fast:12.2f} {v / bare:11.2f} {v / mm:17.2f}")
    print("\nPer gain update, M from Drake:")
    print(f"  CalcMassMatrix + fast path (checked)   {(mm + fast) * 1e6:8.2f} µs")
    print(f"  CalcMassMatrix + bare ω²M, 2ζωM        {(mm + bare) * 1e6:8.2f} µs")
    print(f"  CalcMassMatrix + eigendecomposition    {(mm + eig) * 1e6:8.2f} µs   ({(mm + eig) / (mm + fast):.2f}× the checked fast path, "
          f"{(mm + eig) / (mm + bare):.2f}× the bare one)")
    print(f"  eigendecomposition / fast path         {eig / fast:8.2f}×  (/ bare products: {eig / bare:.1f}×)")
    print(f"  inverse dynamics                       {idyn * 1e6:8.2f} µs   ({idyn / mm:.2f}× CalcMassMatrix; the IDC pays it at every")
    print("                                         derivative evaluation, modal control pays an update only every 0.25 s)")

    # ------------------------------------------------------------------ sweeps
    from diagrams.control.poles import batched_poles, closed_loop_poles
    from diagrams.control.stiffness import cartesian_stiffness, stiffness_ellipsoid
    from diagrams.control.workspace_poles import workspace_configurations

    _, q = workspace_configurations(args.grid)
    N = len(q)
    tp_poles = throughput(lambda: batched_poles(q, poles_equal), N, r)
    tp_poles_modal = throughput(lambda: batched_poles(q, poles_modal), N, r)
    tp_stiff = throughput(lambda: stiffness_ellipsoid(cartesian_stiffness(q, poles_equal)), N, r)
    nd = min(args.drake_configs, N)
    tp_drake = throughput(lambda: [closed_loop_poles(qi, poles_equal) for qi in q[:nd]], nd, max(1, r // 3))
    print(f"\nSweep throughput over {N} configurations (median of {r}):")
    print(f"  poles, batched numpy, equal poles          {tp_poles:12.0f} configurations/s")
    print(f"  poles, batched numpy, per-mode poles       {tp_poles_modal:12.0f} configurations/s")
    print(f"  poles, Drake Linearize + python-control    {tp_drake:12.0f} configurations/s  ({tp_poles / tp_drake:.0f}× slower)")
    print(f"  stiffness K and its ellipsoid, batched     {tp_stiff:12.0f} configurations/s")


if __name__ == "__main__":
    main()
