"""Fixtures of the plotting tests: every test closes its figures; a short simulated trajectory."""

import numpy as np
import pytest

import rne


@pytest.fixture(autouse=True)
def close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def traj():
    return rne.simulate(rne.models.craig3(), np.radians([30, 30, 10]), np.zeros(3), 0.2, dt=0.01)
