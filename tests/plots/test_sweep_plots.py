"""Tests of :mod:`diagrams.plots.sweep_plots`.

Plots of a finished sweep (:mod:`diagrams.studies.sweeps`): a heatmap and a scatter.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.studies.sweeps import load_results


def _fake_table(tmp_path):
    """A results directory with a known 2 × 3 grid of values (no simulation needed)."""
    from diagrams.studies.sweeps import PARTS_DIR, _row, _table, _write_atomic

    out = tmp_path / "plotted"
    (out / PARTS_DIR).mkdir(parents=True)
    rows = []
    for k, (d, w) in enumerate((d, w) for d in (1.0, 2.0) for w in (1.0, 2.0, 3.0)):
        status = "failed" if (d, w) == (2.0, 3.0) else "ok"
        outputs = {"max_tip_error_m": d * 10 + w} if status == "ok" else {}
        rows.append(_row(k, f"id{k}", status, None if status == "ok" else "RuntimeError: x", 0.1, {"duration_s": d, "omega_rad_s": w}, outputs, [], ""))
    for r in rows:
        _write_atomic(_table([r]), out / PARTS_DIR / f"{r['run_id']}.parquet")
    return out


def test_heatmap_cells_are_the_mean_value_per_grid_cell(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from diagrams.plots.sweep_plots import plot_heatmap, save_sweep_plots

    out = _fake_table(tmp_path)
    ax = plot_heatmap(load_results(out), "omega_rad_s", "duration_s")
    cells = ax.collections[0].get_array()
    assert cells.shape == (2, 3)
    assert np.allclose(cells.filled(np.nan)[0], [11, 12, 13])
    assert np.allclose(cells.filled(np.nan)[1, :2], [21, 22]) and cells.mask[1, 2]  # the failed run is blank
    written = save_sweep_plots(out)
    assert [p.name for p in written] == ["heatmap.png", "scatter.png"] and all(p.stat().st_size > 0 for p in written)
    with pytest.raises(ValueError, match="'nope' is not a column"):
        save_sweep_plots(out, value="nope")
