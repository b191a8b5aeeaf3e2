"""Tests of :mod:`diagrams.plots.figures`: Plots in the layout of the paper's Figs. 4–6."""

from __future__ import annotations

import numpy as np

from diagrams.planning.trajectory import quintic_tip_path
from diagrams.simulation.validation import load_scenario


NO_OBSTACLES = ["obstacles=[]"]


def _scenario(*overrides):
    return load_scenario("fig4_obstacle", list(overrides))[1]


#: Limits that cut the feasible set at the goal (shoulder_roll) and leave the start free.
LIMITS = [[0.5, 3.5], [0.3, 2.8], [-1.5, 1.5], [-3.0, -0.2]]


# --------------------------------------------------------------------------- #
# Plots
# --------------------------------------------------------------------------- #
def test_feasible_band_is_feasible_at_cell_by_cell():
    from diagrams.arm.feasibility import feasible_at
    from diagrams.plots.figures import feasible_band

    s = _scenario(*NO_OBSTACLES, "redundancy.objective=joint_centering", f"joint_limits_rad={LIMITS}")
    t = np.linspace(0.0, s.duration_s, 13)
    mask, grid = feasible_band(s, t, 91)
    p = quintic_tip_path(t, s.start, s.goal, s.duration_s)[0]
    brute = feasible_at(np.broadcast_to(p[None], (len(grid), len(t), 3)), grid[:, None], (-1, 1), LIMITS)
    assert np.array_equal(mask, brute)
    assert 0 < mask.mean() < 1  # the limits cut the band


# --------------------------------------------------------------------------- #
# The figures of a hand-made result: which curve is which column, units, titles, the files written
# --------------------------------------------------------------------------- #
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402


def _result(**kw):
    from diagrams.arm.kinematics import forward_kinematics
    from diagrams.simulation.diagram import SimulationResult

    t = np.linspace(0.0, 2.0, 5)
    q = np.column_stack([0.1 * t, 0.5 + 0.2 * t, -0.3 * t, -1.0 + 0.1 * t])
    tau = np.column_stack([10 * t, -20 * t, 5 * t, 1 + 0 * t])
    tip = forward_kinematics(q)
    tip_d = tip + np.array([0.0, 0.0, 0.0123])
    args = dict(
        t=t, q=q, v=0 * q, tau=tau, tip=tip, tip_desired=tip_d, q_desired=q + 0.01, v_desired=0 * q,
        gain_update_times=np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5]), gain_updates=6, sim_time_s=2.0, wall_time_s=0.1,
    )
    args.update(kw)
    return SimulationResult(**args)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_plot_tip_draws_commanded_and_actual_per_axis_and_titles_the_max_error_in_mm():
    from diagrams.plots.figures import plot_tip

    r = _result()
    fig = plot_tip(r, "T")
    axes = fig.axes
    assert len(axes) == 3
    for i, ax in enumerate(axes):
        commanded, actual = ax.get_lines()[:2]
        np.testing.assert_array_equal(commanded.get_ydata(), r.tip_desired[:, i])
        np.testing.assert_array_equal(actual.get_ydata(), r.tip[:, i])
        assert ax.get_ylabel() == f"tip {'xyz'[i]} (m)"
    assert "max |error| 12.3 mm" in fig._suptitle.get_text() and fig._suptitle.get_text().startswith("T\n")


def test_plot_tip_names_the_tool_and_the_orientation_error_for_the_full_arm():
    from diagrams.plots.figures import plot_tip

    fig = plot_tip(_result(extra_summary={"arm": "full", "max_orientation_error_rad": 0.0042}))
    assert fig.axes[0].get_ylabel() == "tool x (m)"
    assert "tool tracking" in fig._suptitle.get_text() and ", orientation 4.2 mrad" in fig._suptitle.get_text()


def test_plot_torques_draws_each_joints_torque_and_titles_the_peak_and_the_update_count():
    from diagrams.plots.figures import plot_torques

    r = _result()
    fig = plot_torques(r)
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert len(lines) == 4
    for i, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_ydata(), r.tau[:, i])
        assert line.get_label().startswith(f"θ{i + 1} ")
    assert "peak |τ| 40.00 Nm" in ax.get_title() and "6 gain updates" in ax.get_title()
    assert ax.get_ylabel() == "commanded torque (Nm)"
    (updates,) = ax.collections  # the updates at or before the last sample: 5 of the 6
    assert len(updates.get_segments()) == 5


def test_plot_joints_draws_degrees_actual_solid_and_desired_dashed():
    from diagrams.plots.figures import plot_joints

    r = _result()
    ax = plot_joints(r).axes[0]
    lines = ax.get_lines()
    assert len(lines) == 8 and ax.get_ylabel() == "joint angle (deg)"
    for i in range(4):
        actual, desired = lines[2 * i], lines[2 * i + 1]
        np.testing.assert_allclose(actual.get_ydata(), r.q[:, i] * 180 / np.pi, rtol=1e-15)
        np.testing.assert_allclose(desired.get_ydata(), r.q_desired[:, i] * 180 / np.pi, rtol=1e-15)
        assert desired.get_linestyle() == "--" and actual.get_color() == desired.get_color()


def test_plot_overview_has_the_three_panels():
    from diagrams.plots.figures import plot_overview

    r = _result()
    fig = plot_overview(r, "title")
    tip_ax, tau_ax, q_ax = fig.axes
    assert "max |error| 12.3 mm" in tip_ax.get_title()
    assert "peak |τ| 40.00 Nm" in tau_ax.get_title() and "6 gain updates" in tau_ax.get_title()
    np.testing.assert_allclose(q_ax.get_lines()[3].get_ydata(), np.degrees(r.q[:, 3]))
    np.testing.assert_array_equal(tau_ax.get_lines()[1].get_ydata(), r.tau[:, 1])
    assert fig._suptitle.get_text() == "title"


def test_segment_boundaries_are_marked_on_every_panel():
    from diagrams.plots.figures import plot_joints

    r = _result()
    r.boundary_times_s = [0.7, 1.4]
    ax = plot_joints(r).axes[0]
    (marks,) = ax.collections
    assert sorted(seg[0][0] for seg in marks.get_segments()) == [0.7, 1.4]


def test_the_contact_figure_needs_a_wall_and_scales_to_twice_the_steady_force(tmp_path):
    from diagrams.plots.figures import plot_contact_force, save_contact

    r = _result()
    with pytest.raises(ValueError, match="no wall"):
        plot_contact_force(r)
    assert save_contact(r, tmp_path / "none") == [] and not (tmp_path / "none").exists()
    F = np.column_stack([np.full(5, 3.0), np.full(5, 4.0), np.zeros(5)])
    w = _result(contact_force_N=F, contact_normal_force_N=np.full(5, 4.0), steady_contact_force_N=4.0, max_contact_force_N=6.5)
    fig = plot_contact_force(w)
    top, bottom = fig.axes
    np.testing.assert_allclose(top.get_lines()[0].get_ydata(), np.full(5, 5.0))  # |F|
    np.testing.assert_array_equal(top.get_lines()[1].get_ydata(), np.full(5, 4.0))  # the normal part
    assert bottom.get_ylim() == (0.0, 8.0)
    assert "max normal force 6.5 N" in fig._suptitle.get_text()
    assert save_contact(w, tmp_path / "made") == [tmp_path / "made" / "contact.png"]
    assert (tmp_path / "made" / "contact.png").stat().st_size > 0


def test_save_all_writes_the_four_figures_and_redundancy_only_when_asked(tmp_path, monkeypatch):
    import diagrams.plots.figures as figures

    made = []
    monkeypatch.setitem(figures.SAVE_OPTIONS, "dpi", 20)  # small files: this test checks names, not pixels
    monkeypatch.setattr(figures, "save_redundancy", lambda result, scenario, out_dir, title="": made.append(scenario) or out_dir / "redundancy.png")
    paths = figures.save_all(_result(), tmp_path / "a" / "b", "t")
    assert [p.name for p in paths] == ["overview.png", "tip.png", "torques.png", "joints.png"]
    assert all(p.stat().st_size > 0 and p.parent == tmp_path / "a" / "b" for p in paths)
    assert made == []
    from types import SimpleNamespace

    s = SimpleNamespace(redundancy=SimpleNamespace(scheme="planned_orbit"), obstacles=[])  # a planned orbit
    paths = figures.save_all(_result(), tmp_path / "c", scenario=s)
    assert [p.name for p in paths][-1] == "redundancy.png" and made == [s]
    assert figures.save_overview(_result(), tmp_path / "c").name == "overview.png"


def test_wrapped_angles_break_the_line_at_each_jump():
    from diagrams.plots.figures import _wrapped_with_gaps

    out, jump = _wrapped_with_gaps([3.0, 3.2, 3.3, 3.0])
    w = np.array([3.0, 3.2 - 2 * np.pi, 3.3 - 2 * np.pi, 3.0])  # by hand: past π, wrapped by −2π
    assert jump.tolist() == [True, False, True]
    np.testing.assert_allclose(out[[0, 2, 3, 5]], w, rtol=0, atol=1e-15)
    assert np.isnan(out[1]) and np.isnan(out[4]) and len(out) == 6
