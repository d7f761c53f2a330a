"""Dask arrays in, dask arrays out (rne._dask), and models that travel (Model.__reduce__).

On dask's local scheduler; the cluster tests are in test_distributed.py.
"""

import contextlib
import inspect
import pickle
import subprocess
import sys

import numpy as np
import pytest

import rne
from rne._dask import PER_STATE, dask_blocks

da = pytest.importorskip("dask.array")
dask = pytest.importorskip("dask")


@pytest.fixture(scope="module")
def arm():
    return rne.models.puma560()                          # 6 joints, friction and armature


@pytest.fixture
def states(rng):
    return tuple(rng.uniform(-2, 2, (200, 6)) for _ in range(3))


def check_lazy(lazy, expected, chunks, rtol=0.0):
    """The lazy result's form, then its numbers: bit for bit when both take one path (``rtol=0``).

    Where the policy may choose differently for a whole batch and for its
    blocks (the compiled kernel once it pays), the paths agree to rounding
    of the dtype: ``rtol``.
    """
    assert isinstance(lazy, da.Array)
    assert lazy.shape == expected.shape and lazy.dtype == expected.dtype and lazy.chunks == chunks
    out = lazy.compute(scheduler="threads")
    assert out.dtype == expected.dtype and out.shape == expected.shape
    if rtol:
        np.testing.assert_allclose(out, expected, rtol=rtol, atol=rtol * np.abs(expected).max())
    else:
        np.testing.assert_array_equal(out, expected)


def test_dynamics_and_kinematics_take_dask_arrays(arm, states):
    q, qd, qdd = states
    Q, QD, QDD = (da.from_array(x, chunks=(50, 6)) for x in states)
    batch = ((50, 50, 50, 50),)
    check_lazy(rne.rnea(arm, Q, QD, QDD), rne.rnea(arm, q, qd, qdd), batch + ((6,),))
    check_lazy(rne.rnea(arm, Q, QD, QDD, gravity=(0, 0, -1.6)), rne.rnea(arm, q, qd, qdd, gravity=(0, 0, -1.6)),
               batch + ((6,),))
    check_lazy(rne.bias_torques(arm, Q, QD), rne.bias_torques(arm, q, qd), batch + ((6,),))
    check_lazy(rne.gravity_torques(arm, Q), rne.gravity_torques(arm, q), batch + ((6,),))
    check_lazy(rne.mass_matrix(arm, Q), rne.mass_matrix(arm, q), batch + ((6,), (6,)))
    check_lazy(rne.forward_dynamics(arm, Q, QD, QDD), rne.forward_dynamics(arm, q, qd, qdd), batch + ((6,),))
    check_lazy(rne.fkine(arm, Q, link=3, tool=(0.1, 0, 0)), rne.fkine(arm, q, link=3, tool=(0.1, 0, 0)),
               batch + ((4,), (4,)))
    check_lazy(rne.jacobian(arm, Q, frame="tool"), rne.jacobian(arm, q, frame="tool"), batch + ((6,), (6,)))
    check_lazy(rne.coriolis_matrix(arm, Q, QD), rne.coriolis_matrix(arm, q, qd), batch + ((6,), (6,)))
    kinetic, potential = rne.energy(arm, Q, QD)           # two results: two dask arrays
    check_lazy(kinetic, rne.energy(arm, q, qd)[0], batch)
    check_lazy(potential, rne.energy(arm, q, qd)[1], batch)


def test_float32_stays_float32_and_kernel_choice_passes_through(arm, states):
    q32 = states[0].astype(np.float32)
    Q32 = da.from_array(q32, chunks=(100, 6))
    check_lazy(rne.mass_matrix(arm, Q32), rne.mass_matrix(arm, q32), ((100, 100), (6,), (6,)),
               rtol=10 * float(np.finfo(np.float32).eps))            # the policy's choice: any path, float32
    check_lazy(rne.mass_matrix(arm, Q32, kernel=False), rne.mass_matrix(arm, q32, kernel=False),
               ((100, 100), (6,), (6,)))                               # one path: bit for bit
    check_lazy(rne.gravity_torques(arm, Q32, kernel=False), rne.gravity_torques(arm, q32, kernel=False),
               ((100, 100), (6,)))


def test_batch_axes_broadcast_and_numpy_arguments_are_cut_alike(arm, rng):
    q = rng.uniform(-2, 2, (4, 60, 6))
    qd = rng.uniform(-2, 2, (60, 6))                     # NumPy, broadcast over the first axis
    qdd = rng.uniform(-2, 2, 6)                          # one state for all
    Q = da.from_array(q, chunks=(2, 30, 6))
    check_lazy(rne.rnea(arm, Q, qd, qdd), rne.rnea(arm, q, qd, qdd), ((2, 2), (30, 30), (6,)))
    lone = da.from_array(q[0, 0], chunks=6)             # one state, as a dask array: a 1-D dask result
    check_lazy(rne.rnea(arm, lone, qd[0], qdd), rne.rnea(arm, q[0, 0], qd[0], qdd), ((6,),))
    Q1 = da.from_array(q[:1], chunks=(1, 20, 6))         # a broadcast axis of length 1 in the dask argument
    check_lazy(rne.rnea(arm, Q1, da.from_array(q, chunks=(1, 20, 6)), qdd),
               rne.rnea(arm, q[:1], q, qdd), ((1, 1, 1, 1), (20, 20, 20), (6,)))


def test_mismatched_chunks_are_rechunked_to_the_first_dask_argument(arm, states):
    q, qd, qdd = states
    Q, QD = da.from_array(q, chunks=(80, 6)), da.from_array(qd, chunks=(30, 6))
    check_lazy(rne.rnea(arm, Q, QD, qdd), rne.rnea(arm, q, qd, qdd), ((80, 80, 40), (6,)))
    check_lazy(rne.rnea(arm, q, QD, qdd), rne.rnea(arm, q, qd, qdd), (QD.chunks[0], (6,)))


def test_bad_dask_arguments_are_refused_clearly(arm, states):
    q, qd, qdd = states
    with pytest.raises(ValueError, match=r"q is chunked along its last axis.*rechunk\(\{-1: -1\}\)"):
        rne.rnea(arm, da.from_array(q, chunks=(50, 3)), qd, qdd)
    with pytest.raises(TypeError, match="gravity must not be a dask array"):
        rne.rnea(arm, da.from_array(q, chunks=(50, 6)), qd, qdd, gravity=da.zeros(3))
    with pytest.raises(TypeError, match="gravity must not be a dask array"):
        rne.rnea(arm, q, qd, qdd, gravity=da.zeros(3))       # no per-state dask array: still not pulled in
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 6\)"):
        rne.rnea(arm, da.from_array(q[:, :5], chunks=(50, 5)), qd, qdd)     # at once, not at compute time
    with pytest.raises(ValueError, match="batch shapes do not broadcast"):
        rne.rnea(arm, da.from_array(q, chunks=(50, 6)), qd[:7], qdd)
    with pytest.raises(ValueError, match="link must be in 0..6"):
        rne.fkine(arm, da.from_array(q, chunks=(50, 6)), link=9)
    Q = da.from_array(q, chunks=(50, 6))
    with pytest.raises(ValueError, match=r"unknown chunk sizes.*compute_chunk_sizes"):
        rne.rnea(arm, Q[Q[:, 0] > 0], qd[0], qdd[0])
    bad = q.copy()
    bad[120, 2] = np.nan                                # values are checked block by block, when computed
    lazy = rne.rnea(arm, da.from_array(bad, chunks=(50, 6)), qd, qdd)
    with pytest.raises(ValueError, match="q contains NaN"):
        lazy.compute(scheduler="sync")


def test_the_decorator_keeps_the_signature_and_suits_new_functions(rng):
    assert inspect.signature(rne.energy) == inspect.signature(rne.energy.__wrapped__)
    assert (str(inspect.signature(rne.mass_matrix))
            == "(model: 'Model', q: 'ArrayLike', kernel: 'bool | None' = None) -> 'FloatArray'")
    assert rne.rnea.__doc__.startswith("Inverse dynamics") and rne.rnea.__module__ == "rne.dynamics"
    assert pickle.loads(pickle.dumps(rne.rnea)) is rne.rnea     # blocks call the public function by reference
    assert set(PER_STATE) >= {"q", "qd", "qdd", "tau", "f_tool", "f_ext"}

    @dask_blocks
    def pair(model, q, qd, qdd, *, f_ext=None, scale=1.0):  # like rnea_derivatives: a tuple of (..., n, n)
        tau = rne.rnea(model, q, qd, qdd)
        if f_ext is not None:
            tau = tau - f_ext.sum(axis=-1)
        return scale * tau[..., :, None] * tau[..., None, :], np.asarray(scale * tau, np.float32)

    model = rne.models.planar3()
    q, qd, qdd = (rng.uniform(-1, 1, (90, 3)) for _ in range(3))
    f_ext = rng.uniform(-1, 1, (90, 3, 6))
    A, B = pair(model, da.from_array(q, chunks=(30, 3)), qd, qdd, f_ext=f_ext, scale=2.0)
    a, b = pair(model, q, qd, qdd, f_ext=f_ext, scale=2.0)
    check_lazy(A, a, ((30, 30, 30), (3,), (3,)))
    check_lazy(B, b, ((30, 30, 30), (3,)))
    with pytest.raises(ValueError, match=r"f_ext is chunked along its last 2 axes.*\{-1: -1, -2: -1\}"):
        pair(model, q, qd, qdd, f_ext=da.from_array(f_ext, chunks=(30, 1, 6)))
    with pytest.raises(TypeError, match="no per-state argument"):
        dask_blocks(lambda model, x: x)


def test_rne_does_not_import_dask_unless_given_a_dask_array():
    code = ("import sys, numpy as np, rne; m = rne.models.planar3(); q = np.zeros((30, 3)); "
            "rne.rnea(m, q, q, q); rne.fkine(m, q); rne.simulate(m, q[0], q[0], 0.01); rne.distributed.MIN_PART; "
            "print([k for k in sys.modules if k.split('.')[0] in ('dask', 'distributed')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------- models travel
def test_a_model_pickles_small_and_unpickles_to_one_object_per_content():
    m = rne.models.puma560().replace(name="puma560, pickled")       # a content no other test registered
    _ = m.constants
    data = pickle.dumps(m)
    assert len(data) < 8000 and b"Constants" not in data            # derived data does not travel
    assert pickle.loads(data) is m                                   # the process's model of that content
    twin = rne.models.puma560().replace(name="puma560, pickled")
    assert twin is not m and twin.digest == m.digest
    assert pickle.loads(pickle.dumps(twin)) is m                     # the first of equal models stands for all
    assert m.replace(gravity=(0, 0, -1.6)).digest != m.digest
    assert m.replace(viscous=[0, 0, 0, 0, 0, 1e-12]).digest != m.digest
    code = ("import pickle, sys; data = sys.stdin.buffer.read(); a, b = pickle.loads(data), pickle.loads(data); "
            "import rne, numpy as np; q = np.zeros(6); "
            "print(a is b, a._constants is None, a.digest == b.digest, rne.rnea(a, q, q, q).tolist())")
    out = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True)
    assert out.returncode == 0, out.stderr
    same, fresh, digest, tau = out.stdout.decode().strip().split(" ", 3)
    assert (same, fresh, digest) == ("True", "True", "True")           # a new process: one object, built once
    assert eval(tau) == rne.rnea(m, np.zeros(6), np.zeros(6), np.zeros(6)).tolist()


@contextlib.contextmanager
def _registry_cleared():
    """The process's model registry emptied for a while (as in a process that has not met the models)."""
    saved = dict(rne.model.identity._MODELS)
    rne.model.identity._MODELS.clear()
    try:
        yield
    finally:
        rne.model.identity._MODELS.update(saved)


def test_unpickled_models_are_checked_and_read_only():
    m = rne.models.craig3()
    state = m._fields()
    state["mass"] = np.array([1.0, -1.0, 1.0])
    fake = pickle.dumps(m).replace(m.digest.encode(), b"0" * 64)       # a wrong digest: not trusted
    # known by its content: the process's model of that content (m, or an equal model an earlier test left)
    assert pickle.loads(fake) is rne.model.identity._register(m)
    with _registry_cleared():                                           # a process that has not seen m
        restored = pickle.loads(fake)
    assert restored is not m and restored.digest == m.digest and not restored.mass.flags.writeable
    with pytest.raises(ValueError, match="mass must be >= 0"):
        rne.model.identity._restore(rne.Model, "1" * 64, state)


def test_dask_names_a_model_by_its_content():
    from dask.base import tokenize

    assert tokenize(rne.models.craig3()) == tokenize(rne.models.craig3())
    assert tokenize(rne.models.craig3()) != tokenize(rne.models.craig3(viscous=1.0))


def test_errors_name_the_state_in_the_whole_batch_and_the_probe_never_refuses_a_batch():
    """A model singular at q = 0 takes a batch of regular states; a bad state is named by its index in the batch."""
    link = dict(inertia=np.zeros((3, 3)))
    arm = rne.Model.from_mdh([rne.Link(mass=0.0, **link), rne.Link(a=1.0, mass=1.0, com=(1.0, 0, 0), **link)],
                             check_inertia=False)
    with pytest.raises(ValueError, match=r"singular .* at q = \[0.0, 0.0\]"):
        rne.forward_dynamics(arm, np.zeros(2), np.zeros(2), np.zeros(2))
    Q = np.random.default_rng(0).uniform(-1, 1, (6000, 2))
    lazy = da.from_array(Q, chunks=(1000, 2))
    np.testing.assert_array_equal(rne.forward_dynamics(arm, lazy, lazy, lazy).compute(),
                                  rne.forward_dynamics(arm, Q, Q, Q))
    bad = Q.copy()
    bad[5432] = 0.3, np.pi                              # the mass on joint 1's axis
    with pytest.raises(ValueError, match=r"at state 5432 of the batch, q = \[0.3, 3.141593\]"):
        rne.forward_dynamics(arm, da.from_array(bad, chunks=(1000, 2)), lazy, lazy).compute()
