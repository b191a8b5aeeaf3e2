"""Fit the joint reference of many random moves and count how the fits ended.

Draws start and goal uniformly in the cube [-1.6, 1.6]³ m and T in [2, 20] s,
keeps the moves that the scenario validation accepts (reachable, feasible,
away from singularities), fits each one's joint reference
(:func:`diagrams.planning.scenario_reference.joint_reference`) and prints how many
converged, how many stopped at the rounding floor of the rate error, how many
failed, and the largest errors reached::

    python tools/reference_fit_survey.py --n 1000 --scheme orbit_angle --seed 11
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from tqdm import tqdm


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=200, help="valid moves to fit (default 200)")
    parser.add_argument("--scheme", choices=("orbit_angle", "pseudo_inverse"), default="orbit_angle")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error(f"--n must be >= 1, got {args.n}")

    from diagrams.planning.scenario_reference import joint_reference
    from diagrams.config.scenario import ScenarioError
    from diagrams.simulation.validation import load_scenario, validate

    _, base = load_scenario("fig4")
    rng = np.random.default_rng(args.seed)
    floor = failed = 0
    worst_value = worst_rate_rel = 0.0
    failures = []
    with tqdm(total=args.n, unit="fit", file=sys.stderr) as bar:
        done = 0
        while done < args.n:
            s = dataclasses.replace(
                base,
                start=rng.uniform(-1.6, 1.6, 3).tolist(),
                goal=rng.uniform(-1.6, 1.6, 3).tolist(),
                duration_s=float(rng.uniform(2.0, 20.0)),
                redundancy=dataclasses.replace(base.redundancy, scheme=args.scheme),
            )
            try:
                validate(s)
            except ScenarioError:
                continue
            done += 1
            bar.update()
            try:
                fit = joint_reference(s)
            except RuntimeError as exc:
                failed += 1
                failures.append(f"start={s.start} goal={s.goal} duration_s={s.duration_s}: {exc}")
                continue
            floor += fit.rate_floor_reached
            worst_value = max(worst_value, fit.max_error_rad)
            worst_rate_rel = max(worst_rate_rel, fit.max_rate_error_rad_s / fit.rate_tolerance_rad_s)
    print(f"{args.n} valid {args.scheme} moves (seed {args.seed}): {args.n - failed} fitted, "
          f"{floor} of them at the rounding floor of the rate error, {failed} failed")
    print(f"largest value error {worst_value:.3g} rad; largest rate error / its bound {worst_rate_rel:.3g}")
    for line in failures:
        print("failed:", line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
