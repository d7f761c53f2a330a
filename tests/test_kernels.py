

def generic_loop(m, method, q, qd, tau_fn, steps, h):
    from rne.integrate import _stepper

    step = _stepper(method)
    f = lambda t, q, qd: (rne.forward_dynamics(m, q, qd, tau_fn(t, q, qd), kernel=False), tau_fn(t, q, qd))  # noqa: E731
    Q, A = [q], []
    for k in range(steps):
        q, qd, start = step(f, k * h, q, qd, h)
        Q.append(q)
        A.append(start[0])
    return np.array(Q), np.array(A), qd


@pytest.mark.parametrize("method", ["euler", "semi_implicit_euler", "midpoint", "rk4"])
def test_simulate_on_floats_equals_generic_loop(method):
    m = rne.models.puma560()
    q0, qd0 = rne.models.puma560.qn, np.full(6, 0.3)
    torque = lambda t, q, qd: -2.0 * qd + np.sin(t)  # noqa: E731
    for tau_arg, tau_fn in ((None, lambda t, q, qd: np.zeros(6)), (np.arange(6.0), lambda t, q, qd: np.arange(6.0)),
                            (torque, torque)):
        tr = rne.simulate(m, q0, qd0, 0.02, torque=tau_arg, dt=1e-3, method=method)
        Q, A, qd = generic_loop(m, method, q0, qd0, tau_fn, 20, 1e-3)
        assert rel(tr.q, Q) < 1e-12 and rel(tr.qdd[:-1], A) < 1e-10, (method, tau_arg)
        assert tr.q.shape == (21, 6) and tr.tau.shape == (21, 6)
        th, thd = rne.update(m, np.arange(6.0), 0.02, q0, qd0, dt=1e-3, method=method)
        Q, A, qd = generic_loop(m, method, q0, qd0, lambda t, q, qd: np.arange(6.0), 20, 1e-3)
        assert rel(th, Q[-1]) < 1e-12 and rel(thd, qd) < 1e-10


def test_simulate_singular_model_raises():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    with pytest.raises(ValueError, match="mass matrix is singular"):
        rne.simulate(m, np.zeros(2), np.zeros(2), 0.01)
