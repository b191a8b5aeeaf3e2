"""Tests of :mod:`diagrams.studies.tip_force`.

The tip's response to a constant force: eq. (12) checked by simulation of the held loop.
"""

import numpy as np
import pytest

from diagrams.control.modal import ModalPoles
from diagrams.control.stiffness import cartesian_stiffness
from diagrams.control.workspace_poles import nominal_configuration
from diagrams.studies.tip_force import tip_force_response


EQUAL = ModalPoles.equal(2.4, 1.0)


SMALL_FORCE_N = np.array([0.005, -0.003, 0.008])


@pytest.fixture(scope="module")
def pushed():
    q = nominal_configuration()
    return q, tip_force_response(q, SMALL_FORCE_N), tip_force_response(q, 0.5 * SMALL_FORCE_N)


def test_simulated_deflection_is_compliance_times_force(pushed):
    """Steady state Δx = K⁻¹F to a relative 1e-3, settled within 4.5 s (ζ = 1 at 2.4 rad/s:
    (1 + ωt) e^(−ωt) = 1e-3 at t = 3.85 s)."""
    q, r, _ = pushed
    np.testing.assert_allclose(r.predicted_m, np.linalg.solve(cartesian_stiffness(q, EQUAL), SMALL_FORCE_N), rtol=1e-12)
    assert r.final_relative_error <= 1e-3
    assert 3.0 < r.settling_time_s < 4.5
    assert np.dot(r.deflection_m[-1], r.force_N) > 0  # it yields the way it is pushed
    assert r.t[-1] == pytest.approx(10.0)


def test_remaining_error_is_the_nonlinearity_not_the_integrator(pushed):
    """Half the force halves the relative error (0.4–0.6×): the residual is first order in
    the deflection, i.e. the geometry, not integration error (accuracy 1e-11)."""
    _, r, r_half = pushed
    assert 1e-6 < r.final_relative_error
    assert 0.4 < r_half.final_relative_error / r.final_relative_error < 0.6
