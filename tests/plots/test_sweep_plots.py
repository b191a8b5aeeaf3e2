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


def _png_bytes(out):
    """Each figure's bytes, inode and mtime: a rewrite with the same bytes still shows."""
    return {p.name: (p.read_bytes(), p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "plots").glob("*.png")}


def test_a_refused_request_writes_nothing_and_leaves_earlier_figures(tmp_path):
    """--scatter nosuch was refused only after it had rewritten plots/heatmap.png."""
    import matplotlib

    matplotlib.use("Agg")
    from diagrams.plots.sweep_plots import save_sweep_plots

    out = _fake_table(tmp_path)
    save_sweep_plots(out)
    before = _png_bytes(out)
    assert set(before) == {"heatmap.png", "scatter.png"}
    for kwargs, words in [
        (dict(scatter="nosuch"), ["scatter x 'nosuch'"]),
        (dict(color="nosuch"), ["colour 'nosuch'"]),
        (dict(heatmap=("duration_s", "nosuch")), ["heatmap y 'nosuch'"]),
        (dict(heatmap=("duration_s", "duration_s")), ["both 'duration_s'", "two different"]),
        (dict(value="status"), ["'status'", "not numbers"]),
        (dict(scatter="run_id"), ["'run_id'", "not numbers"]),
    ]:
        with pytest.raises(ValueError) as exc:
            save_sweep_plots(out, value=kwargs.pop("value", None), heatmap=("omega_rad_s", "duration_s") if "heatmap" not in kwargs else kwargs.pop("heatmap"), **kwargs)
        assert all(w in str(exc.value) for w in words), (str(exc.value), words)
        assert "\n" not in str(exc.value)
        assert _png_bytes(out) == before  # nothing rewritten
    assert not [p for p in (out / "plots").iterdir() if p.name.startswith(".")]  # no temporary file left


def test_a_refused_column_suggests_its_nearest_names_not_all():
    from diagrams.plots.sweep_plots import SUGGESTIONS, _require
    from diagrams.studies.sweeps import _row, _table

    outputs = {f"max_abs_torque_Nm[{i}]": 1.0 + i for i in range(4)} | {"peak_abs_torque_Nm": 4.0, "max_tip_error_m": 0.1}
    outputs |= {f"final_joint_angles_rad[{i}]": 0.0 for i in range(4)}
    table = _table([_row(0, "a", "ok", None, 0.1, {"duration_s": 1.0, "omega_rad_s": 2.0}, outputs, [], "")])
    with pytest.raises(ValueError) as exc:
        _require(table, "max_abs_torque_Nm", "value")
    msg = str(exc.value)
    assert "nearest" in msg and "max_abs_torque_Nm[0]" in msg and "final_joint_angles_rad[0]" not in msg and "run_id" not in msg
    assert msg.count(",") <= SUGGESTIONS - 1
    with pytest.raises(ValueError, match="nearest are max_tip_error_m") as exc:
        _require(table, "max_tip_eror_m", "value")
    with pytest.raises(ValueError) as exc:
        _require(table, "zzzzzz", "value")
    assert "summary columns include max_tip_error_m, peak_abs_torque_Nm" in str(exc.value) and "duration_s" not in str(exc.value)
    _require(table, "peak_abs_torque_Nm", "value")  # a column: no error


def test_a_sweep_with_no_ok_run_says_so_instead_of_not_a_column(tmp_path):
    from diagrams.plots.sweep_plots import save_sweep_plots
    from diagrams.studies.sweeps import _row, _write_part, PARTS_DIR

    out = tmp_path / "empty"
    (out / PARTS_DIR).mkdir(parents=True)
    for k, w in enumerate((-1.0, 0.0)):
        _write_part(_row(k, f"i{k}", "invalid", "omega_rad_s must be > 0", None, {"omega_rad_s": w}, {}, [], None), out)
    with pytest.raises(ValueError) as exc:
        save_sweep_plots(out)
    assert "no 'ok' run" in str(exc.value) and "0 ok, 0 failed, 2 invalid" in str(exc.value) and "not a column" not in str(exc.value)
    assert not (out / "plots").exists()


def test_a_corrupt_spec_copy_is_named(tmp_path):
    from diagrams.plots.sweep_plots import save_sweep_plots, varying_inputs
    from diagrams.studies.sweeps import SPEC_COPY

    out = _fake_table(tmp_path)
    (out / SPEC_COPY).write_bytes(b"\xff\xfe{")
    with pytest.raises(ValueError, match=r"cannot read .*spec.yaml.*the sweep's spec"):
        save_sweep_plots(out)
    (out / SPEC_COPY).write_text('{"grid": {"omega_rad_s": [1, 2, 3]}}')
    assert varying_inputs(load_results(out), out / SPEC_COPY) == ["omega_rad_s", "duration_s"]
    assert varying_inputs(load_results(out)) == ["duration_s", "omega_rad_s"]


def test_a_heatmap_with_no_ok_run_or_one_axis_twice_is_refused():
    from diagrams.plots.sweep_plots import plot_heatmap
    from diagrams.studies.sweeps import _row, _table

    rows = [_row(k, f"r{k}", "failed", "RuntimeError: x", 0.1, {"duration_s": 1.0 + k, "omega_rad_s": 2.0}, {"max_tip_error_m": 0.1}, [], "") for k in range(2)]
    with pytest.raises(ValueError, match="no 'ok' run"):
        plot_heatmap(_table(rows), "duration_s", "omega_rad_s")
    with pytest.raises(ValueError, match="two different"):
        plot_heatmap(_table(rows), "duration_s", "duration_s")


def test_a_figure_that_fails_half_written_leaves_the_earlier_one(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from diagrams.plots.sweep_plots import save_sweep_plots

    out = _fake_table(tmp_path)
    save_sweep_plots(out)
    before = _png_bytes(out)
    real = Figure.savefig

    def half_then_fail(self, fname, *a, **k):
        real(self, fname, *a, **k)
        with open(fname, "r+b") as f:
            f.truncate(100)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", half_then_fail)
    with pytest.raises(OSError):
        save_sweep_plots(out, value="max_tip_error_m")
    monkeypatch.undo()
    assert _png_bytes(out) == before
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["heatmap.png", "scatter.png"]


def test_heatmap_cells_average_several_runs_and_a_random_axis_is_binned():
    import matplotlib

    matplotlib.use("Agg")
    from diagrams.plots.sweep_plots import HEATMAP_BINS, plot_heatmap
    from diagrams.studies.sweeps import _row, _table

    # two runs in each of the 2 x 2 cells: the cell is their mean
    rows, k = [], 0
    for d in (1.0, 2.0):
        for w in (1.0, 2.0):
            for extra in (0.0, 1.0):
                rows.append(_row(k, f"r{k}", "ok", None, 0.1, {"duration_s": d, "omega_rad_s": w}, {"max_tip_error_m": 10 * d + w + extra}, [], ""))
                k += 1
    cells = plot_heatmap(_table(rows), "omega_rad_s", "duration_s").collections[0].get_array().filled(np.nan)
    np.testing.assert_allclose(cells, [[11.5, 12.5], [21.5, 22.5]], rtol=1e-12)
    # 40 distinct x values, > MAX_HEATMAP_LEVELS: HEATMAP_BINS equal bins over [min, max], the max in the last
    rng = np.random.default_rng(3)
    xs = np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 38)])
    rows = [_row(i, f"x{i}", "ok", None, 0.1, {"duration_s": float(x), "omega_rad_s": 1.0}, {"max_tip_error_m": 1.0}, [], "") for i, x in enumerate(xs)]
    ax = plot_heatmap(_table(rows), "duration_s", "omega_rad_s", annotate=False)
    cells = ax.collections[0].get_array().filled(np.nan)
    assert cells.shape == (1, HEATMAP_BINS)
    counts, _ = np.histogram(xs, bins=HEATMAP_BINS, range=(0.0, 1.0))  # numpy's last bin is closed, as ours
    np.testing.assert_array_equal(np.isfinite(cells[0]), counts > 0)


def test_a_heatmap_axis_without_a_value_is_refused():
    from diagrams.plots.sweep_plots import plot_heatmap
    from diagrams.studies.sweeps import _row, _table

    rows = [_row(k, f"r{k}", "ok", None, 0.1, {"duration_s": 1.0 + k, "sim_time_s": None}, {"max_tip_error_m": 0.1}, [], "") for k in range(2)]
    with pytest.raises(ValueError, match=r"heatmap y 'sim_time_s' has no value in the 2 'ok' run\(s\)"):
        plot_heatmap(_table(rows), "duration_s", "sim_time_s")
