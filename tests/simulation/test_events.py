"""``stick_slip``, event-driven Coulomb friction (rne.simulation.events)."""

import numpy as np
import pytest

import rne
from conftest import B0, Q6C, coulomb_arm, switches


def test_event_driven_stick_slip():
    """Holds below the limit, slips above it, comes to rest in the friction cone; the energy balance closes."""
    arm = coulomb_arm()
    held = rne.simulate(arm, Q6C, np.zeros(3), 0.5, torque=[0.0, 0.0, 4.9], dt=0.1, method="stick_slip")
    np.testing.assert_array_equal(held.qd, 0)
    slip = rne.simulate(arm, Q6C, np.zeros(3), 0.5, torque=[0.0, 0.0, 5.5], dt=0.1, method="stick_slip")
    assert np.all(slip.qd[1:, 2] > 0)
    model = rne.models.craig3().replace(coulomb=[15.0, 8.0, 1.0], viscous=2.0)
    tr = rne.simulate(model, B0, np.zeros(3), 3.0, dt=0.01, method="stick_slip", rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(tr.qd[-1], 0)
    assert np.all(np.abs(rne.gravity_torques(model, tr.q[-1])) <= model.coulomb.min(axis=1))
    assert np.all(switches(tr.qd) <= 5 * 3.0)
    assert np.max(np.abs(tr.energy_error())) < 1e-6 * tr.work_friction[-1]
    assert np.all(np.diff(tr.total_energy) <= 1e-9)
    with pytest.raises(ValueError, match="one arm at a time"):
        rne.simulate(model, np.stack([B0, B0]), np.zeros((2, 3)), 0.1, method="stick_slip")
