"""``redundant-arm ik --arm full``: the eight closed-form full-pose IK solutions.

The target is the pose of the SDF's ``tool`` frame in the world: position
``--tip`` (m) and orientation ``--rpy`` (rad), read as Drake's ``RollPitchYaw``
(R = Rz(yaw) Ry(pitch) Rx(roll)).  Every solution's pose error is measured by an
independent forward kinematics, Drake's ``MultibodyPlant`` loaded from
``redundant_arm_7dof.sdf`` (``CalcRelativeTransform`` world → tool).
"""

from __future__ import annotations

import json
import math

import numpy as np

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.arm.seven_dof.geometry import TOOL_LENGTH_M
from diagrams.arm.parameters import NASA_ARM
from diagrams.cli.arguments import CliError, plain, wrap_intervals

__all__ = ["FAR_M", "drake_pose_errors", "run"]

#: A tip farther than this from the shoulder (m) is refused before the wrist centre is computed: far beyond
#: the reach (L1 + L2 + the tool, 2.2 m), where the squares of the kinematics could overflow to "distance inf".
FAR_M = 1e6


def drake_pose_errors(q_list, p_target, R_target):
    """Position (m) and rotation (rad) error of each configuration's tool pose, by Drake's plant.

    Parameters
    ----------
    q_list : sequence of array_like, each shape (7,)
    p_target : array_like, shape (3,)
    R_target : array_like, shape (3, 3)

    Returns
    -------
    list of (float, float)
    """
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    frame = tool_frame(plant)
    out = []
    for q in q_list:
        plant.SetPositions(ctx, np.asarray(q, dtype=float))
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
        out.append(
            (
                float(np.linalg.norm(X.translation() - p_target)),
                float(fk.rotation_error_rad(X.rotation().matrix(), R_target)),
            )
        )
    return out


def run(args) -> int:
    """Run ``ik --arm full`` (``args``: tip, rpy, orbit_angle, json); :mod:`diagrams.cli.ik_command` calls it.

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
        A tip farther from the shoulder than :data:`FAR_M`.
    ValueError
        An unreachable wrist centre, with one line.
    """
    p = np.array(args.tip, dtype=float)
    reach = NASA_ARM.L1_m + NASA_ARM.L2_m + TOOL_LENGTH_M  # no tool frame lies farther from the shoulder
    if math.hypot(*p) > FAR_M:  # refused here, before the wrist centre's squares overflow to "distance inf"
        raise CliError(
            f"--tip {' '.join(plain(x) for x in p)} is at distance {plain(math.hypot(*p))} m from the shoulder; "
            f"the full arm's tool frame reaches at most {plain(reach)} m"
        )
    rpy = np.array(args.rpy if args.rpy is not None else (0.0, 0.0, 0.0), dtype=float)
    R = fk.rpy_to_rotation(rpy)
    sols = fk.all_solutions(p, R, args.orbit_angle)  # raises for an unreachable wrist centre
    limits = fk.orbit_angle_limits(p, R)
    errors = drake_pose_errors(list(sols.values()), p, R)
    rows = [
        {
            "elbow": b.elbow,
            "shoulder": b.shoulder,
            "wrist": b.wrist,
            "q_rad": q.tolist(),
            "position_error_m": e_p,
            "rotation_error_rad": e_r,
        }
        for (b, q), (e_p, e_r) in zip(sols.items(), errors)
    ]
    theta3 = float(fk.wrap_angle(args.orbit_angle))
    out = {
        "arm": "full",
        "tip_m": p.tolist(),
        "rpy_rad": rpy.tolist(),
        "tool_length_m": TOOL_LENGTH_M,
        "wrist_centre_m": fk.wrist_centre(p, R).tolist(),
        "orbit_angle_rad": theta3,
        "complete_orbit": bool(limits.full_circle),
        "feasible_orbit_intervals_rad": wrap_intervals(limits.intervals()),
        "solutions": rows,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    w = out["wrist_centre_m"]
    print(
        f"tool frame at {p.tolist()} m, rpy {rpy.tolist()} rad, orbit angle θ3 = {theta3:g} rad "
        f"(wrist centre [{w[0]:.6g}, {w[1]:.6g}, {w[2]:.6g}] m)"
    )
    print(f"  {limits.describe()}")
    heads = " ".join(f"{'θ%d' % (i + 1):>8s}" for i in range(len(rows[0]["q_rad"])))
    print(f"  {'elbow':>5s} {'shoulder':>8s} {'wrist':>5s}   {heads} (deg)   |Δp| (m)  |ΔR| (rad)")
    for r in rows:
        deg = np.degrees(r["q_rad"])
        print(
            f"  {r['elbow']:+5d} {r['shoulder']:+8d} {r['wrist']:+5d}   "
            + " ".join(f"{d:8.3f}" for d in deg)
            + f"   {r['position_error_m']:.1e}   {r['rotation_error_rad']:.1e}"
        )
    return 0
