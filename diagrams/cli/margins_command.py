"""The ``redundant-arm margins`` subcommand: per-mode loop margins (issue 12, item 5).

::

    redundant-arm margins [--omega W --zeta Z | --modal-poles W1 Z1 ... Wn Zn]
                          [--drive-bandwidth-hz B] [--delay-s D] [--rate-hz R]
                          [--pade-order N] [--json]

Each mode's loop is L = (ω² + 2ζωs)/s² with the drive lag, the delay and the
sampling of :mod:`diagrams.control.loop_margins`; the modal inertia cancels, so the modes
differ only by their (ω, ζ), and with equal poles (eq. 11) all four loops are
the same.  Bad input raises ``ValueError`` with one line (exit status 2).
"""

from __future__ import annotations

import json
import math

from diagrams.cli.analysis_commands import _poles_from_args
from diagrams.cli.arguments import finite
from diagrams.control.loop_margins import DELAY_RANGE_S, DRIVE_BANDWIDTH_RANGE_HZ, PADE_ORDER, PADE_ORDER_RANGE, RATE_RANGE_HZ, mode_margins

__all__ = ["cmd_margins", "register"]


def _fmt(value, spec, none="—"):
    return none if value is None else format(value, spec)


def cmd_margins(args) -> int:
    """Print per-mode gain, phase and delay margins, critical delay and drive bandwidth."""
    poles = _poles_from_args(args)
    pade_order = args.pade_order
    if pade_order != int(pade_order):
        raise ValueError(f"--pade-order must be an integer in [{PADE_ORDER_RANGE[0]}, {PADE_ORDER_RANGE[1]}], got {pade_order:g}")
    cache = {}
    rows = []
    for i, (w, z) in enumerate(zip(poles.omega_rad_s, poles.zeta)):
        if (w, z) not in cache:
            cache[(w, z)] = mode_margins(w, z, args.drive_bandwidth_hz, args.delay_s, args.rate_hz, int(pade_order))
        rows.append({"mode": i + 1, **cache[(w, z)]})
    out = {
        "drive_bandwidth_hz": args.drive_bandwidth_hz,
        "delay_s": args.delay_s,
        "rate_hz": args.rate_hz,
        "pade_order": int(pade_order),
        "loop": "per mode L = (ω² + 2ζωs)/s² · drive · delay, broken at the plant input; modal inertia cancels",
        "null_means": "gain_margin, gain_margin_dB: infinite; phase_crossover_rad_s: none; critical_delay_s: never "
        "unstable; critical_drive_bandwidth_hz: no drive bandwidth stabilises; critical_delay_pade_s, "
        "first_unstable_delay_samples: not computed (sampled / continuous loop)",
        "modes": rows,
        "stable": all(r["stable"] for r in rows),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    drive = "ideal drive" if args.drive_bandwidth_hz is None else f"first-order drive {args.drive_bandwidth_hz:g} Hz"
    rate = "continuous" if args.rate_hz is None else f"ZOH at {args.rate_hz:g} Hz (exact discrete loop)"
    print(f"per-mode loop margins: {drive}, delay {args.delay_s:g} s, {rate}")
    print(
        f"  {'mode':>4s} {'ω':>8s} {'ζ':>6s} {'GM (dB)':>8s} {'PM (deg)':>8s} {'ω_c':>8s} {'DM (ms)':>9s}"
        f" {'τ_crit (ms)':>11s} {'B_crit (Hz)':>11s} {'stable':>6s}"
    )
    for r in rows:
        gm = "inf" if r["gain_margin_dB"] is None else f"{r['gain_margin_dB']:.2f}"
        bw = r["critical_drive_bandwidth_hz"]
        print(
            f"  {r['mode']:4d} {r['omega_rad_s']:8.3f} {r['zeta']:6.3f} {gm:>8s} {r['phase_margin_deg']:8.2f}"
            f" {_fmt(r['crossover_rad_s'], '8.3f'):>8s} {_fmt(None if r['delay_margin_s'] is None else r['delay_margin_s'] * 1e3, '9.3f'):>9s}"
            f" {_fmt(None if r['critical_delay_s'] is None else r['critical_delay_s'] * 1e3, '11.3f'):>11s}"
            f" {'none' if bw is None else f'{bw:.4g}':>11s} {'yes' if r['stable'] else 'NO':>6s}"
        )
    print("  GM gain margin, PM phase margin, ω_c crossover (rad/s), DM delay margin PM/ω_c;")
    print("  τ_crit: delay at which the mode goes unstable (with this drive and rate);")
    print("  B_crit: lowest first-order drive bandwidth keeping it stable (with this delay and rate; none: no drive does)")
    if args.rate_hz is not None:
        print(f"  first unstable whole-sample delay: {', '.join(str(r['first_unstable_delay_samples']) for r in rows)} samples")
    return 0


def register(subparsers) -> None:
    """Add the ``margins`` subcommand.

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.
    """
    from diagrams.cli.analysis_commands import DEFAULT_OMEGA_RAD_S, DEFAULT_ZETA

    mp = subparsers.add_parser("margins", help="per-mode gain/phase/delay margins with drive, delay and sample rate (python-control)")
    mp.add_argument("--omega", type=finite("omega"), help=f"equal-pole natural frequency (rad/s), default {DEFAULT_OMEGA_RAD_S}")
    mp.add_argument("--zeta", type=finite("zeta"), help=f"equal-pole damping ratio, default {DEFAULT_ZETA}")
    mp.add_argument(
        "--modal-poles",
        nargs="+",
        type=finite("modal pole"),
        metavar="W Z",
        help="per-mode poles: ω1 ζ1 ω2 ζ2 ω3 ζ3 ω4 ζ4, modes by increasing modal inertia",
    )
    mp.add_argument(
        "--drive-bandwidth-hz",
        type=finite("--drive-bandwidth-hz", *DRIVE_BANDWIDTH_RANGE_HZ, "Hz"),
        metavar="B",
        help="first-order torque lag bandwidth (Hz); default none (ideal drive)",
    )
    mp.add_argument(
        "--delay-s", type=finite("--delay-s", *DELAY_RANGE_S, "s"), default=0.0, metavar="D", help="loop delay (s), default 0"
    )
    mp.add_argument(
        "--rate-hz",
        type=finite("--rate-hz", *RATE_RANGE_HZ, "Hz"),
        metavar="R",
        help="ZOH controller sample rate (Hz); default none (continuous)",
    )
    mp.add_argument(
        "--pade-order",
        type=finite("--pade-order", *PADE_ORDER_RANGE),
        default=PADE_ORDER,
        metavar="N",
        help=f"Padé order of the delay in the continuous loop (cross-check), default {PADE_ORDER}",
    )
    mp.add_argument("--json", action="store_true", help="machine-readable output")
    mp.set_defaults(func=cmd_margins)
