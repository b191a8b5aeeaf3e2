"""Plots of a finished sweep (:mod:`diagrams.studies.sweeps`): a heatmap and a scatter.

From a notebook::

    from diagrams.studies.sweeps import load_results
    from diagrams.plots.sweep_plots import plot_heatmap, plot_scatter
    table = load_results("out/sweep")
    plot_heatmap(table, "duration_s", "omega_rad_s", "max_tip_error_m")
    plot_scatter(table, "duration_s", "max_tip_error_m", color="omega_rad_s")

From the command line, ``redundant-arm sweep-plot DIR`` (:func:`save_sweep_plots`).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import os
import re
from pathlib import Path

import numpy as np
from diagrams.config.scenario import Scenario
from diagrams.studies.sweeps import load_results, SPEC_COPY

__all__ = ["DEFAULT_VALUE", "column", "input_columns", "plot_heatmap", "plot_scatter", "save_sweep_plots", "varying_inputs"]

#: The summary quantity plotted unless told otherwise.
DEFAULT_VALUE = "max_tip_error_m"
#: A heatmap axis with more distinct values than this is binned (random samples).
MAX_HEATMAP_LEVELS = 25
#: Bins of a binned heatmap axis.
HEATMAP_BINS = 12
#: Nearest column names a refused name suggests (``difflib.get_close_matches``).
SUGGESTIONS = 5


def _scenario_fields() -> set:

    return {f.name for f in dataclasses.fields(Scenario)}


def input_columns(table) -> list:
    """Columns of ``table`` that are scenario inputs (dotted names of :class:`~diagrams.config.scenario.Scenario`).

    Parameters
    ----------
    table : pyarrow.Table
        A sweep's results (:func:`~diagrams.studies.sweeps.load_results`).

    Returns
    -------
    list of str
        In the table's order.
    """
    names = _scenario_fields()
    return [c for c in table.column_names if re.split(r"[.\[]", c, maxsplit=1)[0] in names]


def _require(table, name: str, what: str) -> None:
    """Refuse a name that is not a column, suggesting the nearest column names (never all ~110)."""
    if name in table.column_names:
        return
    if _status(table).size and not (_status(table) == "ok").any() and name not in table.column_names:
        raise ValueError(f"{what} {name!r}: the sweep table has no 'ok' run ({_status_counts(table)}), so it has no summary column to plot")
    near = difflib.get_close_matches(name, table.column_names, n=SUGGESTIONS, cutoff=0.6)
    # a per-joint name without its index: suggest its columns too
    near += [c for c in table.column_names if c.startswith(name + "[") and c not in near][: max(0, SUGGESTIONS - len(near))]
    hint = f"; the nearest are {', '.join(near)}" if near else f"; summary columns include {', '.join(c for c in ('max_tip_error_m', 'peak_abs_torque_Nm', 'final_tip_error_m') if c in table.column_names) or 'none'}"
    raise ValueError(f"{what} {name!r} is not a column of the sweep table{hint}")


def _status_counts(table) -> str:
    status = _status(table)
    return ", ".join(f"{int((status == k).sum())} {k}" for k in ("ok", "failed", "invalid"))


def _require_numeric(table, name: str, what: str) -> None:
    """Refuse a column that is not a number column (a string, a list), naming it."""
    _require(table, name, what)
    import pyarrow.types as pt

    t = table.schema.field(name).type
    if not (pt.is_integer(t) or pt.is_floating(t) or pt.is_boolean(t) or pt.is_null(t)):
        raise ValueError(f"{what} {name!r} is a column of {t} values, not numbers; give a numeric column")


def column(table, name: str, rows=None) -> np.ndarray:
    """Column ``name`` as a float array (null -> NaN), optionally at a boolean mask ``rows``.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep's results (:func:`~diagrams.studies.sweeps.load_results`).
    name : str
        A numeric column.
    rows : ndarray of bool, optional
        Which rows to keep; None for all.

    Raises
    ------
    ValueError
        If ``name`` is not a column, or not a numeric one (named).
    """
    _require_numeric(table, name, "column")
    values = table.column(name).to_pylist()
    out = np.array([np.nan if v is None else v for v in values], dtype=float)
    return out if rows is None else out[rows]


def _status(table) -> np.ndarray:
    return np.array(table.column("status").to_pylist(), dtype=object)


def _is_numeric(table, name) -> bool:
    import pyarrow.types as pt

    t = table.schema.field(name).type
    return pt.is_integer(t) or pt.is_floating(t)


def varying_inputs(table, spec_file=None) -> list:
    """Numeric input columns with more than one value, the spec's swept fields first.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep's results (:func:`~diagrams.studies.sweeps.load_results`).
    spec_file : str, path-like or dict, optional
        The sweep's spec as JSON (its ``grid`` and ``random`` fields give the
        order), or that JSON already read; ignored when None or not a file.

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        A spec file that is not JSON (named).
    """
    cols = [c for c in input_columns(table) if _is_numeric(table, c)]
    varying = [c for c in cols if len(np.unique(column(table, c)[~np.isnan(column(table, c))])) > 1]
    first = []
    spec = spec_file if isinstance(spec_file, dict) else None
    if spec is None and spec_file is not None and Path(spec_file).is_file():
        spec = _spec_copy(Path(spec_file).parent) if Path(spec_file).name == SPEC_COPY else json.loads(Path(spec_file).read_text())
    if spec is not None:
        names = list(spec.get("grid", {})) + list(spec.get("random", {}).get("fields", {}))
        names += [n for n in ("goal", "start") if spec.get("random", {}).get("points", {}).get(n)]
        for n in names:
            first += [c for c in varying if c == n or c.startswith(n + "[")]
    return list(dict.fromkeys(first + varying))


def _levels(x: np.ndarray):
    """(cell index of each value, cell centres, cell edges) of one heatmap axis."""
    u = np.unique(x[~np.isnan(x)])
    if len(u) <= MAX_HEATMAP_LEVELS:
        edges = np.concatenate([[u[0] - 0.5], 0.5 * (u[1:] + u[:-1]), [u[-1] + 0.5]]) if len(u) > 1 else np.array([u[0] - 0.5, u[0] + 0.5])
        if len(u) > 1:
            edges[0], edges[-1] = u[0] - 0.5 * (u[1] - u[0]), u[-1] + 0.5 * (u[-1] - u[-2])
        idx = np.searchsorted(u, x)
        return idx, u, edges, False
    edges = np.linspace(u[0], u[-1], HEATMAP_BINS + 1)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, HEATMAP_BINS - 1)
    return idx, 0.5 * (edges[1:] + edges[:-1]), edges, True


def plot_heatmap(table, x: str, y: str, value: str = DEFAULT_VALUE, ax=None, log=None, annotate=None):
    """Mean of ``value`` over the ``ok`` runs in each (x, y) cell.

    An axis with at most :data:`MAX_HEATMAP_LEVELS` distinct values has one
    equal-width cell per value, labelled with it (a grid, however spaced);
    otherwise it is cut into :data:`HEATMAP_BINS` equal bins (random samples).
    Cells without an ``ok`` run are blank.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep's results (:func:`~diagrams.studies.sweeps.load_results`).
    x, y : str
        The input columns along the axes.
    value : str
        The column whose mean fills the cells.
    ax : matplotlib.axes.Axes, optional
        Where to draw; by default a new figure's.
    log : bool, optional
        Logarithmic colour scale; by default when the values are positive and
        span more than a factor of 100.
    annotate : bool, optional
        Write each cell's value in it; by default for grids of at most 10 × 10.

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    ValueError
        A name that is not a numeric column, x = y, or no ``ok`` run.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    _check_heatmap(table, x, y, value)
    ok = _status(table) == "ok"
    xs, ys, vs = column(table, x, ok), column(table, y, ok), column(table, value, ok)
    ix, xc, xe, xbinned = _levels(xs)
    iy, yc, ye, ybinned = _levels(ys)
    total = np.zeros((len(ye) - 1, len(xe) - 1))
    count = np.zeros_like(total)
    np.add.at(total, (iy, ix), vs)
    np.add.at(count, (iy, ix), 1)
    grid = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    finite = grid[np.isfinite(grid)]
    if log is None:
        log = finite.size > 0 and finite.min() > 0 and finite.max() > 100 * finite.min()
    norm = LogNorm(finite.min(), finite.max()) if log else None
    # Grid axes: equal cells at their indices, labelled with the values.
    gx = xe if xbinned else np.arange(len(xc) + 1) - 0.5
    gy = ye if ybinned else np.arange(len(yc) + 1) - 0.5
    mesh = ax.pcolormesh(gx, gy, np.ma.masked_invalid(grid), shading="flat", cmap="viridis", norm=norm)
    ax.figure.colorbar(mesh, ax=ax, label=value)
    if not xbinned:
        ax.set_xticks(np.arange(len(xc)), [f"{v:g}" for v in xc])
    if not ybinned:
        ax.set_yticks(np.arange(len(yc)), [f"{v:g}" for v in yc])
    if annotate is None:
        annotate = not xbinned and not ybinned and grid.shape[0] <= 10 and grid.shape[1] <= 10
    if annotate:
        for (r, c), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(c, r, f"{v:.3g}", ha="center", va="center", fontsize="small", color="w")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    n_bad = int((~ok).sum())
    ax.set_title(f"{value}: mean over {int(ok.sum())} ok run(s)" + (f", {n_bad} not ok" if n_bad else ""))
    return ax


def plot_scatter(table, x: str, y: str = DEFAULT_VALUE, color: str | None = None, ax=None):
    """``y`` against ``x`` for the ``ok`` runs; failed and invalid runs are marked along the bottom.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep's results (:func:`~diagrams.studies.sweeps.load_results`).
    x : str
        The input column along the x axis.
    y : str
        The summary column plotted.
    color : str, optional
        A column that colours the ``ok`` points.
    ax : matplotlib.axes.Axes, optional
        Where to draw; by default a new figure's.

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    ValueError
        A name that is not a numeric column.
    """
    import matplotlib.pyplot as plt

    _check_scatter(table, x, y, color)
    status = _status(table)
    ok = status == "ok"
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    if ok.any():
        c = column(table, color, ok) if color else None
        sc = ax.scatter(column(table, x, ok), column(table, y, ok), c=c, s=18, cmap="viridis" if color else None, label=f"ok ({int(ok.sum())})")
        if color:
            ax.figure.colorbar(sc, ax=ax, label=color)
    ymin = np.nanmin(column(table, y, ok)) if ok.any() else 0.0
    for name, marker, col in (("failed", "x", "tab:red"), ("invalid", "|", "tab:gray")):
        m = status == name
        if m.any():
            ax.scatter(column(table, x, m), np.full(int(m.sum()), ymin), marker=marker, color=col, label=f"{name} ({int(m.sum())})")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.legend(loc="upper left", fontsize="small")  # fixed placement: "best" is slow
    return ax


def _check_heatmap(table, x: str, y: str, value: str) -> None:
    """Refuse a heatmap that cannot be drawn: a bad column, x = y, or no ``ok`` run."""
    for name, what in ((x, "heatmap x"), (y, "heatmap y"), (value, "value")):
        _require_numeric(table, name, what)
    if x == y:
        raise ValueError(f"heatmap x and y are both {x!r}; give two different columns")
    if not (_status(table) == "ok").any():
        raise ValueError(f"the sweep table has no 'ok' run to plot ({_status_counts(table)})")
    ok = _status(table) == "ok"
    for name, what in ((x, "heatmap x"), (y, "heatmap y")):
        if not np.isfinite(column(table, name, ok)).any():
            raise ValueError(f"{what} {name!r} has no value in the {int(ok.sum())} 'ok' run(s); give a column that does")


def _check_scatter(table, x: str, y: str, color) -> None:
    """Refuse a scatter over a name that is not a numeric column."""
    for name, what in ((x, "scatter x"), (y, "value")) + (((color, "colour"),) if color else ()):
        _require_numeric(table, name, what)


def _save_atomic(fig, path: Path) -> None:
    """Save ``fig`` as PNG through a temporary file and ``os.replace``: a reader never sees half a figure."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _spec_copy(out: Path):
    """The sweep's ``spec.yaml`` (JSON) if readable, refused in one line naming it if it is corrupt."""
    path = out / SPEC_COPY
    if not path.is_file():
        return None
    try:
        spec = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read {str(path)!r}, the sweep's spec: {' '.join(str(exc).split())}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{str(path)!r}, the sweep's spec, is not a mapping")
    return spec


def save_sweep_plots(out, value=None, heatmap=None, scatter=None, color=None) -> list:
    """Write ``out/plots/heatmap.png`` and ``out/plots/scatter.png`` for the sweep in ``out``.

    Defaults: ``value`` = :data:`DEFAULT_VALUE`; the heatmap over the first
    two varying inputs (the spec's swept fields first; skipped if fewer than
    two vary); the scatter against the first varying input.

    Every name is checked before anything is written, and each figure is
    written atomically (temporary file, then ``os.replace``): a refused
    request leaves the figures of an earlier call as they were.

    Parameters
    ----------
    out : str or path-like
        The sweep's output folder.
    value : str, optional
        The summary column plotted.
    heatmap : (str, str), optional
        The heatmap's x and y columns.
    scatter : str, optional
        The scatter's x column.
    color : str, optional
        A column that colours the scatter.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    SweepError
        No sweep results in ``out``, or an unreadable table.
    ValueError
        A name that is not a numeric column (the nearest are suggested), a
        heatmap over one column twice, no varying input and no ``scatter``,
        or no ``ok`` run.
    """
    import matplotlib.pyplot as plt

    out = Path(out)
    table = load_results(out)
    value = value or DEFAULT_VALUE
    if not (_status(table) == "ok").any():
        raise ValueError(f"the sweep in {str(out)!r} has no 'ok' run to plot ({_status_counts(table)})")
    _require_numeric(table, value, "value")
    varying = varying_inputs(table, _spec_copy(out))
    if heatmap is None and len(varying) >= 2:
        heatmap = varying[:2]
    if scatter is None:
        if not varying:
            raise ValueError("no input varies across the sweep; give --scatter X")
        scatter = varying[0]
    if heatmap:
        _check_heatmap(table, heatmap[0], heatmap[1], value)
    _check_scatter(table, scatter, value, color)
    figures = []
    try:  # draw both, then write both: a drawing error writes nothing
        if heatmap:
            figures.append(("heatmap.png", plot_heatmap(table, heatmap[0], heatmap[1], value).figure))
        figures.append(("scatter.png", plot_scatter(table, scatter, value, color=color).figure))
        (out / "plots").mkdir(exist_ok=True)
        written = []
        for name, fig in figures:
            _save_atomic(fig, out / "plots" / name)
            written.append(out / "plots" / name)
        return written
    finally:
        for _, fig in figures:
            plt.close(fig)
