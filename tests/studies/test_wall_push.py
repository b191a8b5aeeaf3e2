"""Tests of :mod:`diagrams.studies.wall_push`.

Wall pushes: the contact force of eqs. (12)–(13) measured by simulation, against its predictions.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import SimulatorConfig

from diagrams.arm.kinematics import forward_kinematics
from diagrams.studies.wall_push import wall_push_study


POINT = (0.6, 1.2, -0.8)


IMPLICIT = SimulatorConfig(integration_scheme="implicit_euler", max_step_size=0.05, accuracy=1e-6, use_error_control=True)


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (-0.5, 0.7, 0.1)])
def test_frictionless_wall_tip_slides_force_is_d_over_compliance(normal):
    (push,) = wall_push_study([normal], point=POINT, friction=0.0, approach_m=0.0, duration_s=2.0, settle_s=4.0)
    assert push.settled
    assert push.simulated_N == pytest.approx(push.slide_N, rel=0.05)
    # it is the slide case, not the stick one: they differ by more than the tolerance here
    assert abs(push.stick_N - push.slide_N) > 0.05 * push.slide_N
    # frictionless: the force on the tip is along n̂
    r = push.result
    f = r.contact_force_N[-1]
    assert np.linalg.norm(f - (f @ push.normal) * push.normal) < 1e-9 * np.linalg.norm(f)
    # the wall's series compliance 1/k_w is 0.1-0.3 % of the force here
    assert 0 < 1 - push.slide_series_N / push.slide_N < 5e-3
    # the penetration: f_n = k_w δ at rest, δ the tip point's depth behind the plane
    depth = -(forward_kinematics(r.final_q) - np.asarray(POINT)) @ push.normal
    assert r.contact_normal_force_N[-1] == pytest.approx(1e5 * depth, rel=2e-3)
    assert r.summary()["steady_contact_force_N"] == pytest.approx(push.simulated_N, rel=1e-12)
    assert r.summary()["max_contact_force_N"] >= push.simulated_N


@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (0.3, -0.5, 0.8)])
def test_sticking_wall_force_is_d_nKn(normal):
    (push,) = wall_push_study(
        [normal],
        point=POINT,
        friction=2.0,
        stiction_tolerance_m_s=1e-5,
        approach_m=0.0,
        duration_s=1.5,
        settle_s=3.0,
        simulator=IMPLICIT,
    )
    assert push.settled
    assert push.simulated_N == pytest.approx(push.stick_N, rel=0.05)
    f = push.result.contact_force_N[-1]
    tangential = np.linalg.norm(f - (f @ push.normal) * push.normal)
    assert tangential > 0.1 * push.simulated_N  # friction holds a real tangential force ...
    assert tangential < 2.0 * push.simulated_N  # ... within the friction cone μ = 2
    # the tip stayed at the goal's foot, within 0.2 mm of tangential creep
    tip = forward_kinematics(push.result.final_q)
    assert np.linalg.norm(tip - np.asarray(POINT) - ((tip - np.asarray(POINT)) @ push.normal) * push.normal) < 2e-4


# --------------------------------------------------------------------------- #
# WallPush's own numbers, on hand-made pushes (no simulation)
# --------------------------------------------------------------------------- #
from diagrams.studies.wall_push import WallPush  # noqa: E402


def _push(friction):
    return WallPush(normal=np.array([0.0, 0.0, 1.0]), depth_m=0.01, friction=friction, simulated_N=9.0, settled=True,
                    stick_N=10.0, slide_N=8.0, slide_series_N=7.5, at_rest_N=9.5, K=np.eye(3), result=None)


def test_a_push_predicts_stick_with_friction_and_slide_without_and_its_error_is_relative_to_the_prediction():
    stuck, sliding = _push(0.5), _push(0.0)
    assert stuck.predicted_N == 10.0 and sliding.predicted_N == 8.0
    assert stuck.relative_error == pytest.approx(0.1, abs=1e-15)  # |9 − 10| / 10
    assert sliding.relative_error == pytest.approx(0.125, abs=1e-15)  # |9 − 8| / 8
    d = sliding.as_dict()
    assert set(d) == {"normal", "depth_m", "friction", "simulated_N", "settled", "stick_N", "slide_N", "slide_series_N",
                      "at_rest_N", "predicted_N", "relative_error"}
    assert d["normal"] == [0.0, 0.0, 1.0] and d["predicted_N"] == 8.0 and d["relative_error"] == pytest.approx(0.125)
    assert (d["stick_N"], d["slide_N"], d["slide_series_N"], d["at_rest_N"], d["simulated_N"]) == (10.0, 8.0, 7.5, 9.5, 9.0)


def test_each_push_starts_approach_in_front_of_the_wall_and_aims_depth_behind_it(monkeypatch):
    """The scenario a push simulates, caught by a stub: start = p + a n̂, goal = p − d n̂, run = T + settle."""
    import diagrams.studies.wall_push as wp

    seen = []

    class Caught(Exception):
        pass

    def stub(scenario):
        seen.append(scenario)
        raise Caught

    monkeypatch.setattr(wp, "simulate", stub)
    n = np.array([0.0, 0.6, 0.8])
    with pytest.raises(Caught):
        wall_push_study([2 * n], point=POINT, depth_m=0.02, friction=0.5, approach_m=0.1, duration_s=1.5, settle_s=2.5)
    (s,) = seen
    np.testing.assert_allclose(s.start, np.asarray(POINT) + 0.1 * n, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.goal, np.asarray(POINT) - 0.02 * n, rtol=0, atol=1e-15)
    assert (s.duration_s, s.sim_time_s, s.goal_behind_wall_m) == (1.5, 4.0, 0.02)
    np.testing.assert_allclose(s.wall.normal, n, rtol=0, atol=1e-15)  # normalised
    assert s.wall.point == list(POINT) and s.wall.friction == 0.5
