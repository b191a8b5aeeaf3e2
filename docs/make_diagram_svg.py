"""Render the closed-loop diagram of the Fig. 4 scenario to ``docs/diagram.svg``.

The figure is Drake's own Graphviz description of the diagram that
``redundant-arm simulate`` runs (``Diagram.GetGraphvizString(max_depth=1)``),
laid out by Graphviz ``dot``.  The plant is drawn split into an inputs node and
an outputs node (Drake's ``plant/split: I/O`` option), so that the feedback loop
reads from left to right.  The SVG is committed, so CI does not need Graphviz;
run this again whenever the diagram changes::

    python docs/make_diagram_svg.py                    # writes docs/diagram.svg
    python docs/make_diagram_svg.py --output /tmp/d.png  # the format follows the suffix
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

DEFAULT_OUTPUT = Path(__file__).resolve().with_name("diagram.svg")
GRAPHVIZ_OPTIONS = {"plant/split": "I/O"}


def graphviz_source(scenario_name: str = "fig4", max_depth: int = 1) -> str:
    """The Graphviz (dot) text of the scenario's closed-loop diagram."""
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.diagram import build_diagram

    _, scenario = load_scenario(scenario_name)
    arm = build_diagram(scenario)
    return arm.diagram.GetGraphvizString(max_depth=max_depth, options=GRAPHVIZ_OPTIONS)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Render the Fig. 4 closed-loop diagram with Graphviz dot.")
    ap.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help=f"output file (default {DEFAULT_OUTPUT})")
    ap.add_argument("--scenario", default="fig4", help="scenario whose diagram is drawn (default fig4)")
    ap.add_argument("--max-depth", type=int, default=1, help="depth of nested diagrams shown (default 1)")
    args = ap.parse_args(argv)
    dot = shutil.which("dot")
    if dot is None:
        print("make_diagram_svg: Graphviz 'dot' is not installed (Debian: apt-get install graphviz)", file=sys.stderr)
        return 2
    fmt = args.output.suffix.lstrip(".").lower() or "svg"
    source = graphviz_source(args.scenario, args.max_depth)
    proc = subprocess.run([dot, f"-T{fmt}"], input=source.encode(), capture_output=True)
    if proc.returncode != 0:
        print(f"make_diagram_svg: dot -T{fmt} failed: {proc.stderr.decode(errors='replace')}", file=sys.stderr)
        return 2
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_bytes(proc.stdout)
    print(f"wrote {args.output} ({len(proc.stdout)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
