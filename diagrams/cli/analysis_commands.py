"""Analysis subcommands of ``redundant-arm``: ``poles``, ``stiffness`` and ``payload-scaling``.

:func:`register` adds them to the main parser's subparsers.  Each prints a
readable table, or JSON with ``--json``; bad input raises ``ValueError`` with a
one-line message naming the value, which ``diagrams.cli.main`` reports with
exit status 2.

::

    redundant-arm poles --q Q1 Q2 Q3 Q4 [--omega W --zeta Z | --modal-poles W1 Z1 ... W4 Z4]
    redundant-arm stiffness --tip X Y Z [--orbit-angle A --elbow ±1 --shoulder ±1] [--omega W]
    redundant-arm payload-scaling [--scenario S] --payload KG
"""

from __future__ import annotations

import json

import numpy as np

from diagrams.cli.arguments import finite, sign, wrap_angle
from diagrams.config.ranges import OMEGA_RANGE_RAD_S, ZETA_RANGE

__all__ = ["cmd_payload_scaling", "cmd_poles", "cmd_stiffness", "register"]

DEFAULT_OMEGA_RAD_S = 2.4
DEFAULT_ZETA = 1.0


# --------------------------------------------------------------------------- #
# poles
# --------------------------------------------------------------------------- #
def _poles_from_args(args):
    from diagrams.control.modal import ModalPoles

    if args.modal_poles is not None:
        if args.omega is not None or args.zeta is not None:
            raise ValueError("give either --omega/--zeta or --modal-poles, not both")
        values = list(args.modal_poles)
        if len(values) != 8:
            raise ValueError(f"--modal-poles needs 8 numbers (ω ζ for each of the 4 modes), got {len(values)}: {values}")
        for i, (w, z) in enumerate(zip(values[0::2], values[1::2])):
            _check_range(f"--modal-poles ω{i + 1}", w, OMEGA_RANGE_RAD_S, " rad/s")
            _check_range(f"--modal-poles ζ{i + 1}", z, ZETA_RANGE, "")
        return ModalPoles(tuple(values[0::2]), tuple(values[1::2]))
    omega = DEFAULT_OMEGA_RAD_S if args.omega is None else args.omega
    zeta = DEFAULT_ZETA if args.zeta is None else args.zeta
    _check_range("--omega", omega, OMEGA_RANGE_RAD_S, " rad/s")
    _check_range("--zeta", zeta, ZETA_RANGE, "")
    return ModalPoles.equal(omega, zeta)


def _check_range(flag, value, bounds, unit):
    lo, hi = bounds
    if not (lo <= value <= hi):
        raise ValueError(f"{flag} must be in [{lo:g}, {hi:g}]{unit}, got {value:g}")


def cmd_poles(args) -> int:
    """Closed-loop poles at q: Drake ``Linearize`` + python-control, against the assigned ones."""
    import control

    from diagrams.arm.dynamics import mass_matrix
    from diagrams.control.modal import modal_decomposition
    from diagrams.control.poles import closed_loop_poles, linearize_closed_loop_diagram, match_poles

    q = np.asarray(args.q, float)
    poles = _poles_from_args(args)
    lam, _ = modal_decomposition(mass_matrix(q))
    report = closed_loop_poles(q, poles)
    assigned = poles.s_plane()
    matched, err = match_poles(report.poles, assigned)
    wn, zeta = np.abs(matched), -matched.real / np.abs(matched)
    _, err_diagram = match_poles(control.poles(linearize_closed_loop_diagram(q, poles)), assigned)
    n = len(poles)
    rows = [
        {
            "mode": int(j % n) + 1,
            "modal_inertia_kg_m2": float(lam[j % n]),
            "assigned": [float(assigned[j].real), float(assigned[j].imag)],
            "closed_loop": [float(matched[j].real), float(matched[j].imag)],
            "error": float(err[j]),
            "wn_rad_s": float(wn[j]),
            "zeta": float(zeta[j]),
        }
        for j in np.argsort(np.arange(2 * n) % n, kind="stable")
    ]
    out = {
        "q_rad": q.tolist(),
        "assigned_omega_rad_s": list(poles.omega_rad_s),
        "assigned_zeta": list(poles.zeta),
        "gains": "equal-pole, eq. (11)" if poles.is_equal else "modal, eq. (9)",
        "poles": rows,
        "max_error": float(err.max()),
        "max_error_diagram_linearization": float(err_diagram.max()),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"q = {np.round(q, 6).tolist()} rad; {out['gains']} gains; plant linearised by Drake, loop closed in python-control")
    print(f"  {'mode':>4s} {'λ (kg m²)':>10s}   {'assigned pole':>22s}   {'closed-loop pole':>22s}   {'|error|':>8s} {'ω_n':>7s} {'ζ':>6s}")
    for r in rows:
        a, c = complex(*r["assigned"]), complex(*r["closed_loop"])
        print(
            f"  {r['mode']:4d} {r['modal_inertia_kg_m2']:10.4f}   {a.real:10.6f} {a.imag:+10.6f}j   "
            f"{c.real:10.6f} {c.imag:+10.6f}j   {r['error']:8.1e} {r['wn_rad_s']:7.4f} {r['zeta']:6.4f}"
        )
    print(f"  max |error| {out['max_error']:.1e}; plant + ModalController linearised as one diagram: {out['max_error_diagram_linearization']:.1e}")
    if min(poles.zeta) == 1.0:
        print("  (ζ = 1 makes each mode a double pole, computed only to about √(ε κ(M) ‖A‖ ω), ~1e-7 rad/s here)")
    return 0


# --------------------------------------------------------------------------- #
# stiffness
# --------------------------------------------------------------------------- #
def cmd_stiffness(args) -> int:
    """Cartesian stiffness (eq. 13) at a tip position, and what 100 N does there."""
    from diagrams.arm.kinematics import inverse_kinematics
    from diagrams.control.modal import ModalPoles
    from diagrams.control.stiffness import cartesian_stiffness, compliance_dcgain, stiffness_ellipsoid

    p = np.asarray(args.tip, float)
    _check_range("--omega", args.omega, OMEGA_RANGE_RAD_S, " rad/s")
    args.orbit_angle = wrap_angle(args.orbit_angle)
    q = inverse_kinematics(p, args.orbit_angle, args.elbow, args.shoulder)
    poles = ModalPoles.equal(args.omega, DEFAULT_ZETA)
    K = cartesian_stiffness(q, poles)
    k, V = stiffness_ellipsoid(K)
    C_pc = compliance_dcgain(q, poles)
    check = float(np.max(np.abs(C_pc @ K - np.eye(3))))
    force = 100.0
    out = {
        "tip_m": p.tolist(),
        "orbit_angle_rad": args.orbit_angle,
        "elbow": args.elbow,
        "shoulder": args.shoulder,
        "q_rad": q.tolist(),
        "omega_rad_s": args.omega,
        "stiffness_N_per_m": K.tolist(),
        "principal_stiffness_N_per_m": k.tolist(),
        "principal_directions": V.T.tolist(),
        "deflection_under_100N_m": {"stiffest_direction": force / k[-1], "most_compliant_direction": force / k[0]},
        "dcgain_check_max_abs_C_K_minus_I": check,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"tip {p.tolist()} m, θ3 = {args.orbit_angle:g} rad, elbow {args.elbow:+d}, shoulder {args.shoulder:+d}: "
        f"q = {np.round(q, 6).tolist()} rad; all poles at ω = {args.omega:g} rad/s"
    )
    print("  K = (J S Kp⁻¹ Sᵀ Jᵀ)⁻¹ (N/m), eq. (13):")
    for row in K:
        print("    " + " ".join(f"{x:12.4f}" for x in row))
    print(f"  {'principal stiffness (N/m)':>27s}   direction (unit)      100 N deflects the tip by")
    for ki, vi in zip(k, V.T):
        print(f"  {ki:27.4f}   [{vi[0]:+.4f} {vi[1]:+.4f} {vi[2]:+.4f}]   {force / ki:8.4f} m")
    print(f"  python-control dcgain (force → deflection) · K − I: max |entry| {check:.1e}")
    print("  (deflections are the linearised Δx = K⁻¹F; for |Δx| this large the arm is far from linear)")
    return 0


# --------------------------------------------------------------------------- #
# payload-scaling
# --------------------------------------------------------------------------- #
def cmd_payload_scaling(args) -> int:
    """Eq. (16): simulate nominal, payload and scaled runs; print T′, ω′ and the peak torques."""
    from diagrams.studies.payload_scaling import scale_for_payload
    from diagrams.config.scenario import load_scenario

    from diagrams.simulation.preflight import check_work

    name, scenario = load_scenario(args.scenario)
    check_work(scenario)
    res = scale_for_payload(scenario, args.payload, verify=True)
    out = {"scenario": name, **res.as_dict()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"scenario {name}, payload {res.payload_mass_kg:g} kg (eq. 16: T′ = T √(τ_payload/τ_nominal), ω′ = ω T/T′)")
    print(f"  {'':28s} {'T (s)':>8s} {'ω (rad/s)':>10s} {'rule 2π·4/T':>12s} {'peak |τ| (Nm)':>14s}")
    print(f"  {'nominal, no payload':28s} {res.duration_s:8.3f} {res.omega_rad_s:10.4f} {res.bandwidth_rule_rad_s:12.4f} {res.peak_torque_nominal_Nm:14.4f}")
    print(f"  {'payload, nominal T':28s} {res.duration_s:8.3f} {res.omega_rad_s:10.4f} {res.bandwidth_rule_rad_s:12.4f} {res.peak_torque_payload_Nm:14.4f}")
    print(
        f"  {'payload, scaled T′':28s} {res.scaled_duration_s:8.3f} {res.scaled_omega_rad_s:10.4f} "
        f"{res.scaled_bandwidth_rule_rad_s:12.4f} {res.peak_torque_scaled_Nm:14.4f}"
    )
    print(
        f"  T′/T = {res.time_scale:.4f}; scaled peak / nominal peak = "
        f"{res.peak_torque_scaled_Nm / res.peak_torque_nominal_Nm:.4f}"
    )
    return 0


def register(subparsers) -> None:
    """Add the ``poles``, ``stiffness`` and ``payload-scaling`` subcommands.

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.
    """
    sp = subparsers.add_parser("poles", help="closed-loop poles at a configuration (Drake Linearize + python-control)")
    sp.add_argument("--q", nargs=4, type=finite("joint angle"), required=True, metavar=("Q1", "Q2", "Q3", "Q4"), help="joint angles (rad)")
    sp.add_argument("--omega", type=finite("omega"), help=f"equal-pole natural frequency (rad/s), default {DEFAULT_OMEGA_RAD_S}")
    sp.add_argument("--zeta", type=finite("zeta"), help=f"equal-pole damping ratio, default {DEFAULT_ZETA}")
    sp.add_argument(
        "--modal-poles",
        nargs="+",
        type=finite("modal pole"),
        metavar="W Z",
        help="per-mode poles: ω1 ζ1 ω2 ζ2 ω3 ζ3 ω4 ζ4, modes by increasing modal inertia",
    )
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_poles)

    st = subparsers.add_parser("stiffness", help="Cartesian stiffness (eq. 13) at a tip position")
    st.add_argument("--tip", nargs=3, type=finite("tip coordinate"), required=True, metavar=("X", "Y", "Z"), help="tip position (m)")
    st.add_argument("--orbit-angle", type=finite("orbit angle"), default=0.0, help="θ3 (rad), default 0")
    st.add_argument("--elbow", type=sign, default=-1, help="sign of θ4, default -1 (the fig4 branch)")
    st.add_argument("--shoulder", type=sign, default=1, help="sign of √D, default +1 (the fig4 branch)")
    st.add_argument("--omega", type=finite("omega"), default=DEFAULT_OMEGA_RAD_S, help=f"all poles at ω (rad/s), default {DEFAULT_OMEGA_RAD_S}")
    st.add_argument("--json", action="store_true", help="machine-readable output")
    st.set_defaults(func=cmd_stiffness)

    ps = subparsers.add_parser("payload-scaling", help="eq. (16): stretch T for a payload, verified by simulation")
    ps.add_argument("--scenario", default="fig4", help="a named scenario or a YAML file, default fig4")
    ps.add_argument("--payload", type=finite("payload"), required=True, metavar="KG", help="payload mass (kg), in (0, 100]")
    ps.add_argument("--json", action="store_true", help="machine-readable output")
    ps.set_defaults(func=cmd_payload_scaling)
