"""Ensembles on a real cluster (rne.distributed): LocalCluster(n_workers=2, processes=True), started once.

Also what the splitting rests on: a sub-batch simulated alone gives exactly the
rows of the whole batch for the fixed-step methods (when it takes the same
path), while scipy's adaptive step control couples the trajectories of a batch.
"""

import dataclasses
import os
import warnings

import numpy as np
import pytest

import rne
from rne.codegen.kernels import LOOP
from rne.simulation import METHODS

distributed = pytest.importorskip("distributed")
da = pytest.importorskip("dask.array")

# the Puma's Coulomb friction under fixed-step methods, alike on the cluster and in one process
pytestmark = pytest.mark.filterwarnings("ignore::rne.CoulombWarning")

TAU6C = np.array([20.0, 5.0, 1.0])


def fields(tr):
    return {f.name: getattr(tr, f.name) for f in dataclasses.fields(tr)}


def assert_identical(a, b):
    """Two Trajectories equal bit for bit: every array (values, shape, dtype) and every other field."""
    for name, x in fields(a).items():
        y = getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, name
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x is y or x == y, name


def friction_arm():
    return rne.models.craig3(viscous=2.0).replace(coulomb=0.3)


def ensemble(rng, n, N, dtype=np.float64):
    return tuple(rng.uniform(-1, 1, (N, n)).astype(dtype) for _ in range(3))


# --------------------------------------------------------------------------- the ground it stands on
@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_a_sub_batch_gives_the_rows_of_the_whole_batch(backend, rng, method, dtype):
    """Bit for bit, on each path (the path held fixed: which one the policy takes by then depends on the time)."""
    if backend == "numba" and method == "implicit_damping" and dtype == np.float64:
        pytest.skip("the compiled implicit step takes 15-20 s to build: the slow tier checks it "
                    "(test_a_sub_batch_of_the_compiled_implicit_step)")
    _sub_batches(rng, method, dtype)


@pytest.mark.slow
def test_a_sub_batch_of_the_compiled_implicit_step(rng, monkeypatch):
    """The case the fast tier skips: implicit_damping on its compiled step, sub-batches bit for bit.

    Compiling the step raises none of numba's performance warnings.
    """
    from rne.codegen import cache, policy

    if not cache.TIER:
        pytest.skip("the compiled tier is off")
    from numba.core.errors import NumbaPerformanceWarning

    monkeypatch.setattr(policy, "BACKEND", "numba")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NumbaPerformanceWarning)
        _sub_batches(rng, "implicit_damping", np.float64)
    slow = [str(w.message) for w in caught if issubclass(w.category, NumbaPerformanceWarning)]
    assert not slow, slow


def _sub_batches(rng, method, dtype):
    arm = friction_arm()
    q0, qd0, tau = ensemble(rng, 3, 80, dtype)
    whole = rne.simulate(arm, q0, qd0, 0.03, torque=tau, method=method)
    for s in (slice(0, LOOP + 1), slice(LOOP + 1, 80), slice(30, 57)):
        part = rne.simulate(arm, q0[s], qd0[s], 0.03, torque=tau[s], method=method)
        for name in ("q", "qd", "qdd", "tau", "work_tau", "work_friction"):
            np.testing.assert_array_equal(getattr(part, name), getattr(whole, name)[:, s], err_msg=name)
        assert part.nfev == whole.nfev


def test_adaptive_step_control_couples_a_batch(rng):
    """RK45 on a batch controls the error of the stacked state: a trajectory run alone takes other steps.

    The two agree to the tolerance, not bit for bit; `rne.distributed` therefore
    runs adaptive methods trajectory by trajectory.
    """
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.array([[0, 0, 0], [0.5, -0.3, 0.2]])
    whole = rne.simulate(arm, q0, np.zeros(3), 1.0, torque=TAU6C, method="RK45", dt=0.1, rtol=1e-8, atol=1e-10)
    alone = rne.simulate(arm, q0[0], np.zeros(3), 1.0, torque=TAU6C, method="RK45", dt=0.1, rtol=1e-8, atol=1e-10)
    gap = np.max(np.abs(alone.q - whole.q[:, 0]))
    assert 0 < gap < 1e-5


# --------------------------------------------------------------------------- on the cluster
@pytest.fixture(scope="module")
def client():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                 # e.g. a port in use
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
        c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.mark.parametrize("method", ["rk4", "euler", "implicit_damping"])
def test_simulate_equals_one_process_bit_for_bit(client, rng, method):
    arm = friction_arm()
    q0, qd0, tau = ensemble(rng, 3, 120)
    one = rne.simulate(arm, q0, qd0, 0.06, torque=tau, method=method, dt=2e-3, every=0.01)
    for chunk in (None, 30, 50):                         # 2 parts, 4, and 2 with the remainder 20 joined
        assert_identical(rne.distributed.simulate(arm, q0, qd0, 0.06, torque=tau, method=method, dt=2e-3,
                                                  every=0.01, client=client, chunk=chunk), one)


def test_batch_shapes_dtypes_and_shared_arguments(client, rng):
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + rng.uniform(-0.2, 0.2, (4, 20, 3)).astype(np.float32)
    q0 = q0.astype(np.float32)
    qd0 = np.zeros(3, np.float32)                        # one velocity for all
    one = rne.simulate(arm, q0, qd0, 0.2, torque=TAU6C.astype(np.float32), dt=0.01)
    tr = rne.distributed.simulate(arm, q0, qd0, 0.2, torque=TAU6C.astype(np.float32), dt=0.01, client=client)
    assert tr.q.shape == (21, 4, 20, 3) and tr.q.dtype == np.float32 and tr.model is arm
    assert_identical(tr, one)
    small = q0[0, :LOOP]                                 # at most LOOP states: one part, as the whole batch
    assert_identical(rne.distributed.simulate(arm, small, qd0, 0.2, dt=0.01, client=client),
                     rne.simulate(arm, small, qd0, 0.2, dt=0.01))
    lone = rne.distributed.simulate(arm, q0[0, 0], qd0, 0.2, torque=TAU6C, dt=0.01, client=client)
    assert_identical(lone, rne.simulate(arm, q0[0, 0], qd0, 0.2, torque=TAU6C, dt=0.01))     # one arm

    def pd(t, q, qd):                                    # a callable torque acts on each part's states
        return -20.0 * (q - 1.0) - 2.0 * qd

    assert_identical(rne.distributed.simulate(arm, q0[0], qd0, 0.2, torque=pd, dt=0.01, client=client, chunk=LOOP + 1),
                     rne.simulate(arm, q0[0], qd0, 0.2, torque=pd, dt=0.01))


def test_adaptive_and_stick_slip_run_each_trajectory_alone(client, rng):
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + rng.uniform(-0.3, 0.3, (5, 3))
    tau = TAU6C * rng.uniform(0.5, 1.5, (5, 1))
    tr = rne.distributed.simulate(arm, q0, np.zeros(3), 0.5, torque=tau, method="RK45", dt=0.05, client=client, chunk=2)
    alone = [rne.simulate(arm, q0[i], np.zeros(3), 0.5, torque=tau[i], method="RK45", dt=0.05) for i in range(5)]
    for i, a in enumerate(alone):
        for name in ("q", "qd", "qdd", "tau", "work_tau", "work_friction"):
            np.testing.assert_array_equal(getattr(tr, name)[:, i], getattr(a, name), err_msg=name)
    np.testing.assert_array_equal(tr.t, alone[0].t)
    assert tr.nfev == sum(a.nfev for a in alone) and tr.q.shape == (11, 5, 3)
    batch = rne.simulate(arm, q0, np.zeros(3), 0.5, torque=tau, method="RK45", dt=0.05)
    assert np.max(np.abs(tr.q - batch.q)) < 1e-6                               # to the tolerance
    puma = rne.models.puma560()                                                # Coulomb friction: stick-slip
    q0 = rng.uniform(-0.5, 0.5, (2, 6))
    tr = rne.distributed.simulate(puma, q0, np.zeros(6), 0.1, method="stick_slip", dt=0.05, client=client)
    for i in range(2):
        np.testing.assert_array_equal(tr.q[:, i], rne.simulate(puma, q0[i], np.zeros(6), 0.1, method="stick_slip",
                                                               dt=0.05).q)


def test_bad_arguments_and_no_client(client, rng, monkeypatch):
    arm = friction_arm()
    q0, qd0, tau = ensemble(rng, 3, 60)
    with pytest.raises(ValueError, match=f"chunk must be at least {LOOP + 1}"):
        rne.distributed.simulate(arm, q0, qd0, 0.1, client=client, chunk=10)
    with pytest.raises(ValueError, match="chunk must be a positive number"):
        rne.distributed.simulate(arm, q0, qd0, 0.1, client=client, chunk=0.5)
    with pytest.raises(ValueError, match="torque must have the batch shape"):
        rne.distributed.simulate(arm, q0, qd0, 0.1, torque=tau[:7], client=client)
    with pytest.raises(ValueError, match=r"q0 must have shape \(\.\.\., 3\)"):
        rne.distributed.simulate(arm, q0[:, :2], qd0, 0.1, client=client)
    with pytest.raises(ValueError, match="method must be one of"):
        rne.distributed.simulate(arm, q0, qd0, 0.1, method="rk5", client=client)
    with pytest.raises(ValueError, match="every must be a multiple"):             # raised by a worker, re-raised here
        rne.distributed.simulate(arm, q0, qd0, 0.1, every=0.0015, client=client)
    one = rne.simulate(arm, q0, qd0, 0.02)
    assert_identical(rne.distributed.simulate(arm, q0, qd0, 0.02), one)           # the default client

    def none():
        raise ValueError("No clients found")

    monkeypatch.setattr(distributed, "get_client", none)
    with pytest.raises(ValueError, match=r"no dask.distributed client.*Client\('scheduler:8786'\)"):
        rne.distributed.simulate(arm, q0, qd0, 0.1)


def count_kernels():
    """On a worker: count the kernels generated from now on."""
    from rne.codegen import cache, kernels

    class Counting(kernels.Kernel):
        built = []

        def __init__(self, *args, **kwargs):
            Counting.built.append(args[1])
            super().__init__(*args, **kwargs)

    cache.Kernel = Counting
    return True


def kernels_built():
    from rne.codegen import cache

    return list(cache.Kernel.built)


def test_dask_arrays_on_the_cluster_build_kernels_once_per_worker(client, rng):
    arm = rne.models.puma560()
    q = rng.uniform(-2, 2, (3000, 6))
    Q = da.from_array(q, chunks=(250, 6))                # 12 chunks on 2 workers, twice
    client.run(count_kernels)
    for _ in range(2):
        np.testing.assert_array_equal(rne.rnea(arm, Q, Q, Q).compute(), rne.rnea(arm, q, q, q))
    built = client.run(kernels_built)
    assert sorted(built.values()) == [["rnea"], ["rnea"]]       # each worker generated the kernel once


class KillOnce:
    """A torque that kills its worker process the first time the simulation passes ``at`` seconds."""

    def __init__(self, flag, at):
        self.flag, self.at = flag, at

    def __call__(self, t, q, qd):
        if t >= self.at:
            try:
                os.close(os.open(self.flag, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                pass
            else:
                os._exit(1)                              # the worker dies mid-computation
        return np.broadcast_to(TAU6C, q.shape)


def test_a_worker_killed_mid_computation_is_retried(client, rng, tmp_path):
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    q0 = np.radians([-60.0, 90.0, 30.0]) + rng.uniform(-0.2, 0.2, (60, 3))
    torque = KillOnce(str(tmp_path / "killed"), at=0.1)
    before = set(client.run(os.getpid).values())
    tr = rne.distributed.simulate(arm, q0, np.zeros(3), 0.2, torque=torque, dt=0.01, client=client)
    assert (tmp_path / "killed").exists()                      # a worker did die
    client.wait_for_workers(2)
    assert set(client.run(os.getpid).values()) != before      # ... and was replaced by its nanny
    torque_after = KillOnce(str(tmp_path / "killed"), at=0.1)  # the flag exists: the same torque, no kill
    assert_identical(tr, rne.simulate(arm, q0, np.zeros(3), 0.2, torque=torque_after, dt=0.01))


def test_parts_on_different_tiers_are_stated():
    """Each part reports the path it took on its worker; parts that differ (no longer bit for bit) warn."""
    from rne.distributed import TierWarning, _tiers

    same = [{"q": 1, "tier": "compiled"}, {"q": 2, "tier": "compiled"}]
    with warnings.catch_warnings():
        warnings.simplefilter("error", TierWarning)
        assert _tiers(same) == [{"q": 1}, {"q": 2}]
    with pytest.warns(TierWarning, match=r"different paths on their workers \(compiled: 1, pure: 2 parts\)"):
        _tiers([{"tier": "pure"}, {"tier": "compiled"}, {"tier": "pure"}])


def test_a_run_on_the_cluster_states_no_tier_field(client):
    arm = rne.models.planar3()
    q0 = np.zeros((4, 3))
    tr = rne.distributed.simulate(arm, q0, q0, 0.02, torque=np.ones(3), dt=0.01, client=client)
    assert not hasattr(tr, "tier") and tr.q.shape[1:] == (4, 3)
