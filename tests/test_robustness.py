"""Robustness: property-based identities over random models, bad input, threads, magnitudes.

Hypothesis example counts are set per test (``max_examples``); the whole file
runs a few hundred random models and states.
"""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

import rne  # noqa: E402
from conftest import random_inertia, random_links, rel_err  # noqa: E402

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


def random_rotation(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def random_tree(rng, n, friction=True, depth_first=False):
    """A random kinematic tree in rne's normal form: random parents and placements.

    ``depth_first`` numbers every subtree contiguously (each body's parent is on
    the path to the previous body), the order Pinocchio's algorithms assume.
    """
    parent = [-1]
    for i in range(1, n):
        if depth_first:
            path = [-1]
            j = i - 1
            while j >= 0:
                path.append(j)
                j = parent[j]
            parent.append(int(rng.choice(path)))
        else:
            parent.append(int(rng.integers(-1, i)))
    parent = np.array(parent)
    placement = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        placement[i, :3, :3] = random_rotation(rng)
        placement[i, :3, 3] = rng.uniform(-0.5, 0.5, 3)
    return rne.Model(
        parent=parent, prismatic=rng.random(n) < 0.3, placement=placement, frame=np.tile(np.eye(4), (n, 1, 1)),
        mass=rng.uniform(0.1, 5, n), com=rng.uniform(-0.3, 0.3, (n, 3)),
        inertia=np.array([random_inertia(rng, 0.2) for _ in range(n)]),
        armature=rng.uniform(0, 0.1, n), viscous=rng.uniform(0, 1, n) * friction,
        coulomb=rng.uniform(0, 1, (n, 2)) * friction, gravity=rng.normal(size=3) * 5,
    )


def random_model(seed, n, kind):
    rng = np.random.default_rng(seed)
    if kind in ("tree", "dfs-tree"):
        return random_tree(rng, n, depth_first=kind == "dfs-tree"), rng
    build = rne.Model.from_dh if kind == "dh" else rne.Model.from_mdh
    return build(random_links(rng, n, friction=True), gravity=rng.normal(size=3) * 5), rng


models = st.tuples(st.integers(0, 2**32 - 1), st.integers(1, 8), st.sampled_from(["dh", "mdh", "tree"]))


@settings(max_examples=60, **SETTINGS)
@given(models)
def test_identities_on_random_models(spec):
    model, rng = random_model(*spec)
    n = model.n
    q, qd, qdd = rng.normal(size=n) * 2, rng.normal(size=n) * 3, rng.normal(size=n) * 3
    M = rne.mass_matrix(model, q)
    assert np.array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0
    Z = model.replace(gravity=(0, 0, 0))
    cols = np.array([rne.rnea(Z, q, np.zeros(n), e) for e in np.eye(n)]).T
    assert rel_err(M, cols) < 1e-12
    tau = rne.rnea(model, q, qd, qdd)
    h = rne.bias_torques(model, q, qd)
    assert rel_err(M @ qdd + h, tau) < 1e-12
    C = rne.coriolis_matrix(model, q, qd)
    assert rel_err(C @ qd + rne.gravity_torques(model, q) + rne.friction_torques(model, qd), h) < 1e-11
    assert rel_err(rne.forward_dynamics(model, q, qd, tau), qdd) < 1e-9 * np.linalg.cond(M)


@settings(max_examples=25, **SETTINGS)
@given(models)
def test_batch_equals_loop_and_float32(spec):
    model, rng = random_model(*spec)
    n = model.n
    q, qd, qdd = (rng.normal(size=(3, n)) for _ in range(3))
    tau = rne.rnea(model, q, qd, qdd)
    loop = np.array([rne.rnea(model, *s) for s in zip(q, qd, qdd)])
    assert rel_err(tau, loop) < 1e-13
    M = rne.mass_matrix(model, q)
    assert rel_err(M, np.array([rne.mass_matrix(model, x) for x in q])) < 1e-13
    tau32 = rne.rnea(model, q.astype(np.float32), qd.astype(np.float32), qdd.astype(np.float32))
    assert tau32.dtype == np.float32 and rel_err(tau32, tau) < 1e-4
    M32 = rne.mass_matrix(model, q.astype(np.float32))
    assert M32.dtype == np.float32 and rel_err(M32, M) < 1e-4


@settings(max_examples=10, **SETTINGS)
@given(models)
def test_energy_balance_of_a_short_simulation(spec):
    """Total energy changes by the work of the torques minus the friction losses."""
    model, rng = random_model(*spec)
    n = model.n
    tau = rng.normal(size=n)
    tr = rne.simulate(model.replace(coulomb=0.0), rng.normal(size=n), rng.normal(size=n), 0.05, torque=tau, dt=1e-4)
    E = tr.total_energy
    power = np.einsum("ti,ti->t", tr.qd, tr.tau - rne.friction_torques(tr.model, tr.qd))
    work = np.sum((power[1:] + power[:-1]) / 2) * 1e-4  # trapezoid
    scale = max(1.0, np.max(np.abs(E)), abs(work))
    assert abs(E[-1] - E[0] - work) < 1e-6 * scale


#: One model for every example: a model built per example would regenerate (or reload) its kernels each time.
CRAIG3 = rne.models.craig3()

garbage = st.one_of(
    st.none(), st.text(max_size=3), st.booleans(), st.complex_numbers(allow_nan=False),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.just([1.0, float("nan"), 0.0]), st.just([[0.0, 0.0, 0.0], [0.0]]), st.just(np.zeros((2, 4))),
)


@pytest.mark.filterwarnings("ignore::rne.StabilityWarning")   # a huge but finite qd is a stiff state: it says so
@settings(max_examples=150, **SETTINGS)
@given(garbage, st.sampled_from(["q", "qd", "qdd", "tau", "gravity"]))
def test_bad_inputs_raise_value_or_type_errors(bad, slot):
    model = CRAIG3
    good = dict(q=[0.1, 0.2, 0.3], qd=[0.0, 1.0, 0.0], qdd=[0.0, 0.0, 1.0], tau=[1.0, 0.0, 0.0], gravity=None)
    args = {**good, slot: bad}
    calls = [
        lambda: rne.rnea(model, args["q"], args["qd"], args["qdd"], gravity=args["gravity"]),
        lambda: rne.forward_dynamics(model, args["q"], args["qd"], args["tau"], gravity=args["gravity"]),
        lambda: rne.mass_matrix(model, args["q"]),
        lambda: rne.energy(model, args["q"], args["qd"]),
        lambda: rne.jacobian(model, args["q"]),
        lambda: rne.update(model, args["tau"], 0.01, args["q"], args["qd"], dt=0.005),
    ]
    for call in calls:
        try:
            out = call()
        except (ValueError, TypeError):
            continue
        # accepted input must be a valid input and give finite numbers
        for arr in out if isinstance(out, tuple) else (out,):
            assert np.all(np.isfinite(arr))


@pytest.mark.parametrize("bad, error", [
    (dict(period=-1.0), ValueError), (dict(period=float("nan")), ValueError), (dict(dt=0.0), ValueError),
    (dict(method="RK45"), ValueError), (dict(method=4), ValueError), (dict(period="1"), TypeError),
])
def test_bad_update_arguments(bad, error):
    args = dict(period=0.01, dt=0.005, method="euler") | bad
    with pytest.raises(error):
        rne.update(rne.models.craig3(), [0, 0, 0], args["period"], [0, 0, 0], [0, 0, 0],
                   dt=args["dt"], method=args["method"])


@pytest.mark.parametrize("field, value", [
    ("viscous", "fast"), ("mass", [1, 2]), ("gravity", (0, 0, np.nan)), ("prismatic", ["x", "y", "z"]),
    ("inertia", np.zeros((3, 2, 2))), ("placement", np.full((3, 4, 4), np.inf)),
])
def test_bad_model_fields(field, value):
    with pytest.raises((ValueError, TypeError), match=field):
        rne.models.craig3().replace(**{field: value})


def test_missing_urdf_file(tmp_path):
    pytest.importorskip("pinocchio")
    with pytest.raises((FileNotFoundError, ValueError), match="nothere.urdf"):
        rne.Model.from_urdf(tmp_path / "nothere.urdf")


def test_threads_agree():
    """No global mutable state: concurrent calls on one fresh model agree with serial ones."""
    rng = np.random.default_rng(7)
    model = rne.Model.from_dh(random_links(rng, 6, friction=True))
    states = [rng.normal(size=(3, 6)) for _ in range(32)]
    work = lambda s: (rne.rnea(model, *s), rne.forward_dynamics(model, s[0], s[1], s[2]),  # noqa: E731
                      rne.mass_matrix(model, s[0]), rne.mass_matrix(model, s[0].astype(np.float32)))
    with ThreadPoolExecutor(8) as pool:
        parallel = list(pool.map(work, states))
    for s, res in zip(states, parallel):
        for a, b in zip(res, work(s)):
            assert np.array_equal(a, b)


# ------------------------------------------------------------------ magnitudes
def scaled(links, mass=1.0, length=1.0):
    """The same arm with masses times `mass` and lengths times `length`."""
    out = []
    for L in links:
        out.append(rne.Link(a=L.a * length, alpha=L.alpha, d=L.d * length, theta=L.theta, joint=L.joint,
                            mass=L.mass * mass, com=np.asarray(L.com) * length,
                            inertia=np.asarray(L.inertia) * mass * length**2,
                            armature=L.armature * mass * (length**2 if L.joint == "R" else 1.0),
                            gear_ratio=L.gear_ratio))
    return out


@pytest.mark.parametrize("mass", [1e-9, 1e-3, 1e3, 1e6])
@pytest.mark.parametrize("length", [1e-4, 1e-2, 1e2])
def test_scaling_laws_hold_to_round_off(mass, length):
    """Bounds: masses 1e-9..1e6 kg, lengths 1e-4..1e2 m, rates up to 1e3 rad/s keep 1e-12 relative accuracy.

    Scaling masses by mu and lengths by s (gravity by s, prismatic positions by s)
    scales revolute torques by mu s^2 and prismatic forces by mu s, exactly.
    """
    rng = np.random.default_rng(3)
    links = random_links(rng, 6)
    g = np.array([0.0, -3.0, -9.81])
    base = rne.Model.from_dh(links, gravity=g)
    big = rne.Model.from_dh(scaled(links, mass, length), gravity=g * length)
    P = base.prismatic
    q, qd, qdd = rng.normal(size=6), rng.uniform(-1e3, 1e3, 6), rng.normal(size=6) * 1e3
    k = np.where(P, length, 1.0)
    tau0 = rne.rnea(base, q, qd, qdd)
    tau = rne.rnea(big, q * k, qd * k, qdd * k)
    torque_scale = np.where(P, mass * length, mass * length**2)
    assert rel_err(tau / torque_scale, tau0) < 1e-12
    M0, M = rne.mass_matrix(base, q), rne.mass_matrix(big, q * k)
    S = np.outer(1 / k, 1 / k) * mass * length**2
    assert rel_err(M / S, M0) < 1e-12
    qdd_back = rne.forward_dynamics(big, q * k, qd * k, tau)
    assert rel_err(qdd_back / k, qdd) < 1e-9


def test_high_speed_against_pinocchio():
    pin = pytest.importorskip("pinocchio")
    try:
        from pinocchio_ref import to_pinocchio
    except ImportError:
        from tests.pinocchio_ref import to_pinocchio
    rng = np.random.default_rng(11)
    for kind in ("dh", "mdh", "dfs-tree"):
        model, _ = random_model(int(rng.integers(1 << 30)), 7, kind)
        model = model.replace(viscous=0.0, coulomb=0.0)
        pm = to_pinocchio(model)
        d = pm.createData()
        q, qd, qdd = rng.normal(size=7), rng.uniform(-1e3, 1e3, 7), rng.normal(size=7) * 1e2
        assert rel_err(rne.rnea(model, q, qd, qdd), pin.rnea(pm, d, q, qd, qdd)) < 1e-12
        Mp = pin.crba(pm, d, q)
        assert rel_err(rne.mass_matrix(model, q), np.triu(Mp) + np.triu(Mp, 1).T) < 1e-12


def test_to_pinocchio_refuses_a_non_depth_first_tree():
    pytest.importorskip("pinocchio")
    from rne.urdf import to_pinocchio

    rng = np.random.default_rng(5)
    tree = random_tree(rng, 4)
    tree = tree.replace(parent=np.array([-1, -1, 0, 1]))  # body 2 hangs on body 0 after body 1's branch
    with pytest.raises(ValueError, match="depth-first"):
        to_pinocchio(tree)
    to_pinocchio(tree.replace(parent=np.array([-1, 0, 0, -1])))  # depth-first: accepted


def test_to_pinocchio_clips_round_off_and_refuses_a_negative_inertia():
    """A principal moment of -5.4e-20 kg m^2 (round-off of a zero inertia) becomes 0; -1e-3 is refused by name."""
    pin = pytest.importorskip("pinocchio")
    from rne.urdf import to_pinocchio

    rng = np.random.default_rng(6)
    tree = random_tree(rng, 4, friction=False, depth_first=True)
    inertia = tree.inertia.copy()
    inertia[2] = np.diag([0.0, -5.42101e-20, -5.42101e-20])
    rounded = tree.replace(inertia=inertia, check_inertia=False)
    with pytest.raises(RuntimeError, match="positive"):
        pin.Inertia(1.0, np.zeros(3), inertia[2])           # Pinocchio's constructor refuses it as given
    pm = to_pinocchio(rounded)
    np.testing.assert_array_equal(pm.inertias[3].inertia, np.zeros((3, 3)))
    q, qd, qdd = rng.normal(size=(3, 4))
    assert rel_err(pin.rnea(pm, pm.createData(), q, qd, qdd), rne.rnea(rounded, q, qd, qdd)) < 1e-12
    inertia[2] = np.diag([0.02, 0.03, -1e-3])
    with pytest.raises(ValueError, match=r"body 2 \(link '.*'\): .*negative principal moment -0\.001"):
        to_pinocchio(tree.replace(inertia=inertia, check_inertia=False))
