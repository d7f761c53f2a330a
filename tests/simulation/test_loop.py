"""The fixed-step loop (rne.simulation.loop): every stride and the end recorded, a singular arm or a blow-up
stops it.
"""

import numpy as np


def test_the_fixed_step_loop_records_every_stride_and_the_end():
    from rne.simulation.loop import BLOWUP, OK, SINGULAR, fixed_steps

    def step(t, h, x, u, torque, out):                  # x' = x + 1, "qdd, tau" = (t, h)
        out[:1] = x + 1.0
        out[1:] = (t, h)
        return True

    T, X, S = np.empty(5), np.empty((5, 1)), np.empty((5, 2))
    x = np.zeros(1)
    records, status, at = fixed_steps(step, x, None, None, 0.5, 7, 3, T, X, S, np.empty(3))
    assert (records, status, at) == (4, OK, 7) and x[0] == 7.0
    np.testing.assert_array_equal(T[:4], [0.0, 1.5, 3.0, 3.5])
    np.testing.assert_array_equal(X[:4, 0], [0, 3, 6, 7])
    np.testing.assert_array_equal(S[3], [3.5, 0.0])                 # the last sample: evaluated with h = 0
    assert fixed_steps(step, np.zeros(1), None, None, 0.1, 4, 0, T, X, S, np.empty(3))[:2] == (0, OK)
    bad = lambda t, h, x, u, torque, out: t < 0.25      # noqa: E731  a singular mass matrix at t = 0.3
    assert fixed_steps(bad, np.zeros(1), None, None, 0.1, 9, 1, T, X, S, np.zeros(3))[1:] == (SINGULAR, 3)

    def blows(t, h, x, u, torque, out):
        out[:] = np.inf
        return True
    assert fixed_steps(blows, np.zeros(1), None, None, 0.1, 9, 0, T, X, S, np.zeros(3))[1:] == (BLOWUP, 0)
