"""Scenarios: typed YAML, overrides, and errors that name the field or the point."""

import math
from pathlib import Path

import numpy as np
import pytest

from diagrams.config.scenario import Scenario, ScenarioError, apply_overrides, list_scenarios, scenario_to_yaml
from diagrams.simulation.validation import load_scenario, scenario_from_yaml, validate
from diagrams.control.modal import scenario_poles
from diagrams.planning.scenario_reference import start_configuration


def test_named_scenarios_are_the_papers_runs():
    assert set(list_scenarios()) >= {"fig4", "fig5", "payload_T10", "fig6"}
    expected = {
        "fig4": ("orbit_angle", 10.0, 20.0, 2.4, 0.0),
        "fig5": ("pseudo_inverse", 10.0, 20.0, 2.4, 0.0),
        "payload_T10": ("orbit_angle", 10.0, 20.0, 2.4, 100.0),
        "fig6": ("orbit_angle", 20.0, 40.0, 1.2, 100.0),
    }
    for name, (scheme, T, sim, w, m) in expected.items():
        _, s = load_scenario(name)
        assert (s.redundancy.scheme, s.duration_s, s.sim_time, s.omega_rad_s, s.payload_mass_kg) == (scheme, T, sim, w, m)
        assert (s.redundancy.elbow, s.redundancy.shoulder, s.zeta, s.gain_update.period_s) == (-1, 1, 1.0, 0.25)
        assert s.start == [-0.8, 1.0, 0.6] and s.goal == [0.6, 1.2, -0.8]
        assert scenario_poles(s).is_equal and s.model_payload


def test_defaults_from_an_empty_document():
    s = scenario_from_yaml("")
    assert s.sim_time == 2 * s.duration_s == 20.0
    assert s.simulator.integration_scheme == "runge_kutta3" and s.simulator.accuracy == 1e-6


def test_inline_yaml_and_nested_fields():
    s = scenario_from_yaml(
        """
        duration_s: 5.0
        sim_time_s: 7.5
        modal_poles:
          - {omega_rad_s: 1.0, zeta: 0.7}
          - {omega_rad_s: 2.0, zeta: 0.8}
          - {omega_rad_s: 3.0, zeta: 0.9}
          - {omega_rad_s: 4.0}
        gain_update: {mode: pitch_angle, threshold_deg: 2.5}
        simulator: {integration_scheme: runge_kutta5, accuracy: 1.0e-8}
        """
    )
    assert s.sim_time == 7.5
    assert scenario_poles(s).omega_rad_s == (1.0, 2.0, 3.0, 4.0) and scenario_poles(s).zeta == (0.7, 0.8, 0.9, 1.0)
    assert s.gain_update.mode == "pitch_angle" and s.gain_update.period_s == 0.25  # untouched default
    assert s.simulator.integration_scheme == "runge_kutta5" and s.simulator.max_step_size == 0.05


def test_overrides_reach_nested_fields_and_parse_yaml_values():
    name, s = load_scenario(
        "fig4",
        ["omega_rad_s=3", "redundancy.scheme=pseudo_inverse", "start=[0.5,-1.2,0.3]", "simulator.accuracy=1e-9", "model_payload=false"],
    )
    assert name == "fig4"
    assert s.omega_rad_s == 3.0 and s.redundancy.scheme == "pseudo_inverse"
    assert s.start == [0.5, -1.2, 0.3] and s.simulator.accuracy == 1e-9 and s.model_payload is False
    assert apply_overrides({"a": {"b": 1}}, ["a.c=2"]) == {"a": {"b": 1, "c": 2}}


def test_round_trip_through_yaml(tmp_path):
    _, s = load_scenario("fig6")
    path = tmp_path / "mine.yaml"
    path.write_text(scenario_to_yaml(s))
    name, s2 = load_scenario(str(path))
    assert name == "mine"
    assert scenario_to_yaml(s2) == scenario_to_yaml(s)  # SimulatorConfig has no __eq__; compare every field via YAML


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["foo=1"], r"unknown scenario field 'foo'; allowed: description, start"),
        (["gain_update.mod=1"], r"unknown scenario field 'gain_update\.mod'; allowed: mode, period_s"),
        (["simulator.acuracy=1"], r"unknown scenario field 'simulator\.acuracy'"),
        (["start=hello"], r"'start' must be a list, got 'hello'"),
        (["start=[1,2]"], r"'start' must be 3 finite coordinates \(m\), got \[1\.0, 2\.0\]"),
        (["duration_s=0"], r"'duration_s' must be in \[0\.001, 100000\] s, got 0\.0"),
        (["omega_rad_s=-1"], r"'omega_rad_s' must be in \[0\.001, 1000\] rad/s, got -1\.0"),
        (["zeta=0"], r"'zeta' must be in \[0\.001, 100\], got 0\.0"),
        (["sim_time_s=-2"], r"'sim_time_s' must be finite and > 0 s"),
        (["payload_mass_kg=120"], r"'payload_mass_kg' must be in \[0, 100\] kg, got 120\.0"),
        (["model_payload=3"], r"'model_payload' must be true or false, got 3"),
        (["gain_update.mode=sometimes"], r"'gain_update\.mode' must be one of periodic, pitch_angle, continuous"),
        (["gain_update.period_s=0"], r"'gain_update\.period_s' must be finite and > 0 s"),
        (["redundancy.scheme=magic"], r"'redundancy\.scheme' must be one of orbit_angle, pseudo_inverse"),
        (["redundancy.elbow=0"], r"'redundancy\.elbow' must be \+1 or -1, got 0"),
        (["modal_poles=[{omega_rad_s: 1}]"], r"'modal_poles' must list 4 poles"),
        (["modal_poles=[{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: -1}]"], r"'modal_poles\[3\]\.omega_rad_s' must be"),
        (["simulator.integration_scheme=rk9"], r"'simulator\.integration_scheme' must be one of"),
        (["omega_rad_s"], r"must have the form key=value"),
        (["start=[3,0,0]"], r"'start': tip position \[3\.0, 0\.0, 0\.0\] is at distance 3 m .* reachable distances are \[0, 2\] m"),
    ],
)
def test_bad_fields_are_named(overrides, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario("fig4", overrides)


def test_path_outside_the_feasible_orbit_region_names_the_first_point():
    with pytest.raises(ScenarioError, match=r"leaves the region where θ3 = 1\.2 rad is feasible at .*% of the way, tip \[") as exc:
        load_scenario("fig4", ["redundancy.orbit_angle_rad=1.2", "start=[1.2,0.4,0.1]", "goal=[0.3,0.2,1.0]"])
    assert "feasible orbit angles are" in str(exc.value)


def test_path_through_a_singularity_is_rejected():
    with pytest.raises(ScenarioError, match=r"passes a kinematic singularity at .* of the way"):
        load_scenario("fig4", ["start=[0.2,0,1.0]", "goal=[-0.2,0,1.0]"])  # through the shoulder roll axis


def test_unknown_scenario_name_lists_the_named_ones():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'fig9'; shipped scenarios are .*fig4"):
        load_scenario("fig9")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("/no/such/file.yaml")


def test_start_configuration_is_on_the_scenario_branch():
    from diagrams.arm.kinematics import branch_of, forward_kinematics

    _, s = load_scenario("fig4")
    q = start_configuration(s)
    np.testing.assert_allclose(forward_kinematics(q), s.start, atol=1e-12)
    assert branch_of(q) == (-1, 1) and q[2] == 0.0 and math.isfinite(q.sum())
    assert isinstance(s, Scenario)


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_loads_and_validates(name):
    # load_scenario validates: reachable ends, the path inside the feasible orbit region
    _, s = load_scenario(name)
    validate(s)
    assert s.description, f"{name}.yaml has no description"


def test_the_readme_scenario_example(tmp_path):
    """The 'how to add a scenario' example in README.md loads as the text says."""
    path = tmp_path / "my_run.yaml"
    path.write_text(
        '# my_run.yaml: the Fig. 4 manoeuvre with the elbow roll held at 30° and faster poles\n'
        'description: "orbit angle 30 deg, poles at 3 rad/s"\n'
        "omega_rad_s: 3.0\n"
        "redundancy: {orbit_angle_rad: 0.5236}\n"
    )
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert path.read_text().replace('"', "") in readme.replace('"', ""), "README's example differs from this test's"
    _, s = load_scenario(str(path))
    assert s.omega_rad_s == 3.0 and s.redundancy.orbit_angle_rad == 0.5236
    assert s.redundancy.scheme == "orbit_angle" and s.duration_s == 10.0 and s.start == [-0.8, 1.0, 0.6]


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_pickles_to_the_same_yaml(name):
    """A Scenario (with its pydrake SimulatorConfig) survives pickle, as a Dask worker receives it."""
    import pickle

    _, s = load_scenario(name, ["simulator.accuracy=3e-7", "simulator.integration_scheme=runge_kutta5"])
    back = pickle.loads(pickle.dumps(s))
    assert back is not s and back.simulator is not s.simulator
    assert scenario_to_yaml(back) == scenario_to_yaml(s)
    assert (back.simulator.accuracy, back.simulator.integration_scheme) == (3e-7, "runge_kutta5")


def test_a_cached_base_document_is_never_shared_between_scenarios():
    """scenario_from_yaml caches the parsed text; overrides of one call must not leak into the next."""
    text = "omega_rad_s: 2.0\ngain_update: {period_s: 0.5}\n"
    a = scenario_from_yaml(text, ["gain_update.period_s=0.1", "omega_rad_s=3.0"])
    b = scenario_from_yaml(text)
    assert (a.gain_update.period_s, a.omega_rad_s) == (0.1, 3.0)
    assert (b.gain_update.period_s, b.omega_rad_s) == (0.5, 2.0)
    with pytest.raises(ScenarioError, match="duplicate key 'omega_rad_s'"):  # refused at every call, not only the first
        scenario_from_yaml("omega_rad_s: 2.0\nomega_rad_s: 3.0\n")
    with pytest.raises(ScenarioError, match="duplicate key 'omega_rad_s'"):
        scenario_from_yaml("omega_rad_s: 2.0\nomega_rad_s: 3.0\n")


@pytest.mark.parametrize("d", [0.9e-3, 0.999e-3, 1.0e-3, 1.001e-3, 1.019e-3, 1.021e-3, 1.2e-3])
def test_the_singular_path_check_refuses_exactly_where_the_svd_is_below_the_bound(d):
    """A straight path at distance d from the shoulder roll axis (z), θ3 = 0: its smallest singular
    value is d (the Jacobian's θ1 column is ẑ × p, of length d at the closest point).  The check
    screens with the eigenvalues of J Jᵀ and takes the SVD within 2 % of the bound (_SCREEN_MARGIN);
    it must refuse exactly when the SVD, computed here, is below 1e-3 m/rad, and report the SVD's σ."""
    from diagrams.arm.kinematics import inverse_kinematics, tip_jacobian
    from diagrams.simulation.validation import MIN_PATH_SINGULAR_VALUE, PATH_CHECK_SAMPLES

    start, goal = [-0.5, d, 1.0], [0.5, d, 1.0]
    frac = np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)
    path = np.array(start) + frac[:, None] * (np.array(goal) - np.array(start))
    smin = np.linalg.svd(tip_jacobian(inverse_kinematics(path, 0.0, -1, 1))[..., [0, 1, 3]], compute_uv=False)[:, -1]
    assert abs(smin.min() - d) < 1e-12
    bad = np.flatnonzero(smin < MIN_PATH_SINGULAR_VALUE)
    if len(bad) == 0:
        load_scenario("fig4", [f"start={start}", f"goal={goal}"])
        return
    with pytest.raises(ScenarioError) as err:
        load_scenario("fig4", [f"start={start}", f"goal={goal}"])
    assert f"at {frac[bad[0]]:.1%} of the way" in str(err.value)
    assert f"smallest singular value {smin[bad[0]]:.2e} m/rad < 0.001" in str(err.value)
