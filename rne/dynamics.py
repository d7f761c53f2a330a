"""Inverse and forward dynamics: the public functions.

The equations of motion are Craig's eq. 6.59 with friction and armature::

    tau = M(q) qdd + C(q, qd) qd + g(q) + F(qd)

``M`` includes the joint-side armature ``gear_ratio**2 * armature`` on its
diagonal; ``F(qd) = viscous qd + coulomb sign(qd)`` (asymmetric magnitudes for
``qd > 0`` and ``qd < 0``).  Every function is batched: joint arrays have
shape ``(..., n)`` and results keep the leading shape.

Each call is *check, choose, run*: the arguments are checked
(`rne._checks.Batch`), `rne.codegen.policy` chooses between the model's
generated kernel and the reference path, and the chosen one runs.  The
reference path (``kernel=False``) is the algorithm of `rne.algorithms`
itself on NumPy rows; both agree to rounding.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from ._checks import Batch, chunked, gravity as _gravity, named_tool, one_state_again, stack, tool_pose
from ._dask import dask_blocks
from ._vec import Vec
from .algorithms import KINDS, SHAPES, dense
from .algorithms.coriolis import coriolis
from .algorithms.energy import energy as _energy
from .algorithms.kinematics import joint_transforms, world_frames
from .algorithms.rnea import friction
from .codegen import cache, compiled, policy
from .codegen.kernels import LOOP
from .model import Constants, Model
from .numbers import FLOATS, ROWS, Singular
from ._typing import FloatArray

__all__ = [
    "reference",
    "run_compiled",
    "on_floats",
    "on_rows",
    "singular_error",
    "overflow_error",
    "rnea",
    "bias_torques",
    "gravity_torques",
    "friction_torques",
    "mass_matrix",
    "coriolis_matrix",
    "forward_dynamics",
    "energy",
]


_FAST = {kind: cache.fast(kind) for kind in KINDS}
_FAST_RNEA, _FAST_FD = _FAST["rnea"], _FAST["fd"]


def _one_state(model, kind):
    """The one-state runner of a model (`rne.codegen.cache.ModelKernels.one_state`); declines non-models."""
    return cache.of(model).one_state(kind) if type(model) is Model else _decline


def _decline(*arrays):
    return None


def _evaluate(kind, model, gravity, kernel, arrays, options=()):
    """A checked call: the model's kernel where it pays, else the reference path.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    model, gravity, kernel
        The caller's arguments.
    arrays : dict of array_like, shape (..., n)
        The joint arrays by name, in the kind's argument order (wrenches:
        shape ``(..., 6)`` or ``(..., n, 6)``, `rne.algorithms.SHAPES`).
    options : tuple of (str, value)
        The kind's options (a tool point ...).

    Returns
    -------
    ndarray, shape (..., *shape(n))
        ``(..., n)``, ``(..., n, n)``, ``(..., n, p)``: the kind's `rne.algorithms.Kind.shape`.
    """
    b = Batch(model, {k: SHAPES[k](model.n) for k in arrays if k in SHAPES}, **arrays)
    spec = KINDS[kind]
    g = _gravity(model, gravity) if spec.gravity else None
    shape = spec.shape(model.n)
    try:
        store = cache.of(model) if kernel is not False else None      # kernel=False: straight to the algorithm
        if store is not None and policy.use_kernel(store, kernel, kind, b.size, options):
            mode = "arg" if g is not None and g != store.gravity else "model"
            kern = store.get(kind, b.dtype, mode, options)
            comp = store.compiled(kind, b.dtype, mode, options, work=b.size * kern.ops * policy.PURE_PER_OP["rows"])
            if comp is not None:
                out = run_compiled(comp, [b.states(name) for name in arrays] + ([np.array(g, b.dtype)] if mode == "arg"
                                                                                  else []), b.size, kern.size, b.dtype,
                                   kern.ops)
                if not np.isfinite(out).all():
                    raise overflow_error(kind, b, arrays, out.T)
                return out.reshape(b.shape + shape)
            rows = [b[name] for name in arrays]
            out = kern.rows(rows + [g] if mode == "arg" else rows, b.size, b.dtype)
        elif kind in ("mass", "fd") and b.size <= LOOP and b.dtype == np.float64 and \
                cache.of(model).pairs > policy.MAX_PAIRS:
            out = large(kind, model, g, [b[name] for name in arrays])
        else:
            out = reference(kind, model.constants, g, [b[name] for name in arrays], b.dtype, options)
    except Singular as err:
        raise singular_error(model, b["q"][:, err.index or 0], err.index if b.size > 1 else None) from None
    if not np.isfinite(out).all():
        raise overflow_error(kind, b, arrays, out.reshape(shape + (b.size,)))
    return b.matrix(out.reshape(shape + (b.size,)))


def overflow_error(kind: str, b: Batch, arrays: Iterable[str], out: NDArray[Any]) -> ValueError:
    """The error for a result that is not finite although every input is: the inputs overflow the dtype.

    Names the batch state (where there are several) and the argument whose
    largest magnitude is largest, the likeliest culprit (velocities enter
    squared, so ``|qd| > 1e154`` overflows float64).
    """
    bad = np.flatnonzero(~np.isfinite(out.reshape(-1, b.size)).all(axis=0))[0]
    sizes = {name: float(np.abs(b[name][..., bad]).max()) if np.size(b[name][..., bad]) else 0.0 for name in arrays}
    culprit = max(sizes, key=sizes.get)
    where = f" at state {int(bad)} of the batch" if b.size > 1 else ""
    public = {"fd": "forward_dynamics", "mass": "mass_matrix", "bias": "bias_torques", "gravity": "gravity_torques"}
    return ValueError(f"{public.get(kind.split('_f_')[0], kind)}: the result overflows "
                      f"{b.dtype.name}{where}: {culprit} has entries up to {sizes[culprit]:.3g}, too large for "
                      "this model's dynamics (velocities enter squared)")


def large(kind, model, g, rows):
    """``mass`` or ``fd`` for a few states of a large model: `rne.algorithms.dense` (NumPy over the joints).

    The bias of ``fd`` is the Newton-Euler algorithm on Python floats (O(n));
    the mass matrix and its solve are dense NumPy and LAPACK, where the
    reference path's composite-body and factorization steps are O(n depth)
    and O(n depth^2) Python operations (a 1,000-link chain: minutes).

    Returns
    -------
    ndarray, shape (size, N)
    """
    c = model.constants
    gravity = Vec(*g) if g is not None else c.gravity
    columns = []
    for state in zip(*(r.T for r in rows)):
        q = state[0]
        M = dense.mass_matrix(c, q) + np.diag(model.armature_inertia)
        if kind == "mass":
            columns.append(M.reshape(-1))
            continue
        bias = KINDS["rnea"].fn(c, FLOATS, gravity, q.tolist(), state[1].tolist(), [0.0] * c.n)
        columns.append(dense.solve(M, state[2] - np.array(bias, dtype=float)))
    return np.array(columns).T


def run_compiled(comp: Any, states: Sequence[NDArray[Any]], N: int, size: int, dtype: DTypeLike,
                 ops: int) -> NDArray[Any]:
    """A compiled kernel of ``ops`` operations on a batch: inputs ``(N, k)`` (gravity ``(3,)``) -> ``(N, size)``.

    Raises `rne.numbers.Singular` with the first state whose pivot vanished.
    """
    out = np.empty((N, size), dtype)
    if N * ops >= policy.PARALLEL_OPS and compiled.PARALLEL_LOCK.acquire(blocking=False):
        try:
            bad = comp.rows_parallel(*states, out)
        finally:
            compiled.PARALLEL_LOCK.release()
    else:
        bad = comp.rows(*states, out)
    if bad >= 0:
        raise Singular(int(bad))
    return out


def reference(kind: str, c: Constants, g: Sequence[float] | None, rows: Sequence[ArrayLike], dtype: DTypeLike,
              options: tuple[tuple[str, Any], ...] = ()) -> NDArray[Any]:
    """The reference path: the algorithm itself on ``(n, N)`` rows, in bounded chunks.

    Parameters
    ----------
    kind : str
        A key of `rne.algorithms.KINDS`.
    c : rne.model.Constants
    g : sequence of 3 floats or None
        Gravity [m/s^2]; None is the model's.
    rows : list of ndarray, shape (n, N)
    dtype : numpy dtype
    options : tuple of (str, value)
        The kind's options.

    Returns
    -------
    ndarray, shape (size, N)
    """
    spec, kw = KINDS[kind], dict(options)
    g = Vec(*(g if g is not None else c.gravity))
    eps = float(np.finfo(dtype).eps)
    return chunked(lambda *r: stack(spec.fn(c, ROWS, g, *r, eps=eps, **kw), r[0].shape[-1], dtype), *rows)


def on_floats(kind: str, model: Model, kernel: bool | None = None,
              options: tuple[tuple[str, Any], ...] = ()) -> Callable[..., list[float]]:
    """``fn(*lists) -> list``: one kind of one model for repeated one-state calls on floats.

    The model's compiled kernel where the compiled tier has it (lists are
    converted to arrays and back), else its kernel on Python floats where the
    policy takes it, else the algorithm itself on Python floats.  No argument
    checks (the caller's job); a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if not policy.use_kernel(store, kernel, kind, 1):
        spec, c, kw = KINDS[kind], model.constants, dict(options)
        return lambda *x: spec.fn(c, FLOATS, c.gravity, *x, **kw)
    comp = store.compiled(kind, options=options) if kernel is None else None
    if comp is None:
        return store.get(kind, options=options).single
    one, size, array, empty = comp.one, store.get(kind, options=options).size, np.array, np.empty

    def compiled_floats(*lists):                        # lists in, list out, the compiled kernel between
        out = empty(size)
        if not one(*(array(x, float) for x in lists), out):
            raise Singular()
        return out.tolist()
    return compiled_floats


def on_rows(kind: str, model: Model, size: int, dtype: DTypeLike, kernel: bool | None = None,
            options: tuple[tuple[str, Any], ...] = ()) -> Callable[..., NDArray[Any]]:
    """``fn(*rows) -> (size, N)``: one kind for repeated batched calls on ``(n, N)`` rows.

    Chosen once, by the policy, for batches of ``size`` states; no argument
    checks; a vanishing pivot raises `rne.numbers.Singular`.
    """
    store = cache.of(model)
    if policy.use_kernel(store, kernel, kind, size):
        kern = store.get(kind, dtype, options=options)
        return lambda *rows: kern.rows([np.asarray(r) for r in rows], len(rows[0][0]), dtype)
    return lambda *rows: reference(kind, model.constants, None, [np.asarray(r) for r in rows], dtype, options)


def singular_error(model: Model, q: ArrayLike, index: int | None = None) -> ValueError:
    """The error for a singular mass matrix at joint positions ``q`` (n,), state ``index`` of a batch."""
    q = np.asarray(q, float)
    M = reference("mass", model.constants, None, [q[:, None]], np.float64)
    smallest = np.linalg.eigvalsh(M.reshape(model.n, model.n))[0]
    where = "" if index is None else f"state {index} of the batch, "
    return ValueError(
        f"the mass matrix is singular to working precision at {where}q = {np.round(q, 6).tolist()} "
        f"(smallest eigenvalue {smallest:.3g}); check for massless links or zero inertia about a joint axis")


def _wrenched(base, model, gravity, kernel, arrays, f_tool, f_ext, tool):
    """A checked call of kind ``base``; with external wrenches the kind ``base_f_tool``, ``base_f_ext`` ..."""
    if f_tool is None and tool is not None:
        raise ValueError("tool locates f_tool, the wrench at the tool: pass f_tool too (or no tool)")
    wrenches = {k: v for k, v in (("f_tool", f_tool), ("f_ext", f_ext)) if v is not None}
    arrays.update(wrenches)
    tool = named_tool(model, tool) if type(model) is Model else tool
    options = () if f_tool is None or tool is None else (("tool", tuple(tool_pose(tool)[:3, 3].tolist())),)
    return _evaluate("_".join((base, *wrenches)), model, gravity, kernel, arrays, options)


def rnea(model: Model, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: ArrayLike | None = None,
         kernel: bool | None = None, *, f_tool: ArrayLike | None = None, tool: ArrayLike | None = None,
         f_ext: ArrayLike | None = None) -> FloatArray:
    """Inverse dynamics by recursive Newton-Euler (Craig sec. 6.5), with external wrenches.

    Parameters
    ----------
    model : Model
    q, qd, qdd : array_like, shape (..., n)
        Joint positions [rad or m], velocities [rad/s or m/s] and accelerations
        [rad/s^2 or m/s^2].  Leading shapes broadcast.
    gravity : array_like, shape (3,), optional
        Gravity in the base frame [m/s^2]; None uses ``model.gravity``.
    kernel : bool, optional
        None (default): run the model's generated kernel (`rne.codegen`:
        straight-line code, Python floats for one state, NumPy rows for a
        batch) where it pays (`rne.codegen.policy`); False: the reference path
        (the algorithm itself on NumPy rows); True: always the kernel.  The
        results agree to rounding.  The same holds for `bias_torques`,
        `gravity_torques`, `mass_matrix` and `forward_dynamics`.
    f_tool : array_like, shape (..., 6), optional
        ``[f; n]``: the wrench the end effector exerts ON the environment
        (Craig's ``f_{N+1}, n_{N+1}``, sec. 6.5), base-frame axes [N, N m],
        the moment taken about the tool point: the origin of the last link's
        frame (the frame ``fkine(model, q)`` reports), or ``tool``.  ``tau``
        gains ``jacobian(model, q, frame="base", tool=tool).T @ f_tool``.
        Batched like ``q``.
    tool : array_like, shape (3,) or (4, 4), optional
        The tool point [m] in the last link's frame (of a pose, only the origin
        matters: ``f_tool`` is in base axes), e.g. Craig's tool frame {T}.
    f_ext : array_like, shape (..., n, 6), optional
        ``f_ext[..., i, :] = [f; n]``: the wrench the environment exerts ON
        body ``i`` (link ``i + 1``), base-frame axes [N, N m], the moment
        about the origin of that link's frame, ``fkine(model, q, link=i + 1)``.
        ``tau`` loses ``sum_i jacobian(model, q, link=i + 1).T @ f_ext[..., i, :]``.
        Batched like ``q``.

    Returns
    -------
    tau : ndarray, shape (..., n)
        ``M qdd + C qd + g + F(qd)`` [N m or N], armature included, plus the
        wrenches' ``J^T`` terms.

    Examples
    --------
    The Puma 560 at rest pressing on a table: its hand pushes 20 N down (the
    table pushes 20 N up on the hand)::

        arm, q, zero = rne.models.puma560(), rne.models.puma560.qn, np.zeros(6)
        push = np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])          # f_{N+1}: hand ON the table
        tau = rne.rnea(arm, q, zero, zero, f_tool=push)
        J = rne.jacobian(arm, q)                                    # (6, 6), base axes
        np.allclose(tau, rne.gravity_torques(arm, q) + J.T @ push)  # True
        table = np.zeros((6, 6)); table[5] = -push                  # the same, as what acts ON link 6
        np.allclose(tau, rne.rnea(arm, q, zero, zero, f_ext=table))  # True

    Pinocchio's ``pin.rnea(pm, data, q, qd, qdd, fext)`` and ``pin.aba(pm,
    data, q, qd, tau, fext)`` take, per joint, the wrench ON the body in the
    body's local joint frame, moment about the joint-frame origin, and apply
    no friction.  For ``pm = rne.urdf.to_pinocchio(arm)``, or the
    ``pinocchio.Model`` that ``arm`` was built from (``pm =
    pin.buildModelFromUrdf(path)``, ``arm = rne.Model.from_pinocchio(pm)``;
    Pinocchio stores a continuous joint as ``(cos q, sin q)``, hence
    `rne.urdf.pinocchio_configuration`), with ``f_ext`` of shape ``(n, 6)``::

        import pinocchio as pin
        data = pm.createData()
        pq = rne.urdf.pinocchio_configuration(pm, q)                # q itself for to_pinocchio(arm)
        pin.forwardKinematics(pm, data, pq)
        fext = pin.StdVec_Force()
        fext.append(pin.Force.Zero())                               # the universe
        for i in range(arm.n):
            R, o = data.oMi[i + 1].rotation, data.oMi[i + 1].translation
            p = rne.fkine(arm, q, link=i + 1)[:3, 3]                # f_ext's moment point
            f, n = f_ext[i, :3], f_ext[i, 3:] + np.cross(p - o, f_ext[i, :3])
            fext.append(pin.Force(R.T @ f, R.T @ n))
        friction = rne.friction_torques(arm, qd)
        tau = pin.rnea(pm, data, pq, qd, qdd, fext) + friction      # == rne.rnea(arm, q, qd, qdd, f_ext=f_ext)
        qdd_pin = pin.aba(pm, data, pq, qd, tau - friction, fext)   # == rne.forward_dynamics(arm, q, qd, tau,
                                                                    #                         f_ext=f_ext)

    and ``f_tool`` is ``f_ext[n - 1] = -f_tool`` with the moment moved from the
    tool point to the last link frame's origin.
    """
    if gravity is None is kernel is f_tool is tool is f_ext:                        # the one-state fast path
        run = _FAST_RNEA.get(id(model)) or _one_state(model, "rnea")
        out = run(q, qd, qdd)
        if out is None:
            out = one_state_again(run, q, qd, qdd)
        if out is not None:
            return out
    return _rnea(model, q, qd, qdd, gravity, kernel, f_tool=f_tool, tool=tool, f_ext=f_ext)


@dask_blocks
def _rnea(model, q, qd, qdd, gravity=None, kernel=None, *, f_tool=None, tool=None, f_ext=None):
    """`rnea` past its fast path, which declines dask arrays: the checked call, lazy on dask arrays."""
    return _wrenched("rnea", model, gravity, kernel, dict(q=q, qd=qd, qdd=qdd), f_tool, f_ext, tool)


def bias_torques(model: Model, q: ArrayLike, qd: ArrayLike, gravity: ArrayLike | None = None,
                 kernel: bool | None = None) -> FloatArray:
    """Velocity, gravity and friction torques ``h = C qd + g + F(qd) = rnea(q, qd, 0)``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    h : ndarray, shape (..., n)
        [N m or N]
    """
    if gravity is None and kernel is None:                                          # the one-state fast path
        run = _FAST["bias"].get(id(model)) or _one_state(model, "bias")
        out = run(q, qd)
        if out is None:
            out = one_state_again(run, q, qd)
        if out is not None:
            return out
    return _bias_torques(model, q, qd, gravity, kernel)


@dask_blocks
def _bias_torques(model, q, qd, gravity=None, kernel=None):
    """`bias_torques` past its fast path: the checked call, lazy on dask arrays."""
    return _evaluate("bias", model, gravity, kernel, dict(q=q, qd=qd))


def gravity_torques(model: Model, q: ArrayLike, gravity: ArrayLike | None = None,
                    kernel: bool | None = None) -> FloatArray:
    """Gravity load ``g(q)``: the torques that hold the arm still (Corke's gravload).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
    gravity : array_like, shape (3,), optional
        The gravity vector in the base frame [m/s^2] (default the model's).
        It is the third positional argument: gravity torques do not depend
        on the joint velocities, so there is no ``qd``.
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    g : ndarray, shape (..., n)
        [N m or N]

    Raises
    ------
    ValueError
        ``gravity`` is not a 3-vector (e.g. joint velocities given in its place).
    """
    if gravity is not None:
        try:
            shape = np.shape(gravity)
        except ValueError:                                  # ragged: the general check below says so
            shape = (3,)
        if shape != (3,):
            raise ValueError(f"gravity_torques(model, q, gravity): the third positional argument is gravity, a "
                             f"3-vector (x, y, z) [m/s^2], got shape {shape}; if you meant joint velocities, "
                             "gravity torques do not depend on them: call gravity_torques(model, q)")
    if gravity is None and kernel is None:                                          # the one-state fast path
        run = _FAST["gravity"].get(id(model)) or _one_state(model, "gravity")
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    return _gravity_torques(model, q, gravity, kernel)


@dask_blocks
def _gravity_torques(model, q, gravity=None, kernel=None):
    """`gravity_torques` past its fast path: the checked call, lazy on dask arrays."""
    return _evaluate("gravity", model, gravity, kernel, dict(q=q))


def mass_matrix(model: Model, q: ArrayLike, kernel: bool | None = None) -> FloatArray:
    """Joint-space inertia matrix ``M(q)`` (composite rigid body algorithm).

    Parameters
    ----------
    model : Model
    q : array_like, shape (..., n)
        Joint positions [rad or m].
    kernel : bool, optional
        See `rnea`.

    Returns
    -------
    M : ndarray, shape (..., n, n)
        Symmetric positive (semi-)definite; armature ``gear_ratio**2 * armature``
        on the diagonal.
    """
    if kernel is None:                                          # the one-state fast path
        run = _FAST["mass"].get(id(model)) or _one_state(model, "mass")
        out = run(q)
        if out is None:
            out = one_state_again(run, q)
        if out is not None:
            return out
    return _mass_matrix(model, q, kernel)


@dask_blocks
def _mass_matrix(model, q, kernel=None):
    """`mass_matrix` past its fast path: the checked call, lazy on dask arrays."""
    return _evaluate("mass", model, None, kernel, dict(q=q))


def forward_dynamics(model: Model, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, gravity: ArrayLike | None = None,
                     kernel: bool | None = None, *, f_tool: ArrayLike | None = None, tool: ArrayLike | None = None,
                     f_ext: ArrayLike | None = None) -> FloatArray:
    """Joint accelerations from torques: ``M qdd = tau - h`` (CRBA and a sparse ``L^T D L``).

    With external wrenches ``h`` is the bias of `rnea` with them, so that
    ``forward_dynamics(model, q, qd, rnea(model, q, qd, qdd, **w), **w) == qdd``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)
    tau : array_like, shape (..., n)
        Applied joint torques [N m or N].
    gravity : array_like, shape (3,), optional
    kernel : bool, optional
        See `rnea`.
    f_tool, tool, f_ext : optional
        External wrenches, as in `rnea`: ``f_tool`` (..., 6) exerted BY the end
        effector on the environment at the tool point, ``f_ext`` (..., n, 6)
        exerted ON the bodies, base-frame axes [N, N m].

    Returns
    -------
    qdd : ndarray, shape (..., n)
        [rad/s^2 or m/s^2]

    Raises
    ------
    ValueError
        If ``M`` is singular at some state (massless bodies behind a joint, zero
        inertia about a joint axis); the message gives the joint positions.
    """
    if gravity is None is kernel is f_tool is tool is f_ext:                        # the one-state fast path
        run = _FAST_FD.get(id(model)) or _one_state(model, "fd")
        out = run(q, qd, tau)
        if out is None:
            out = one_state_again(run, q, qd, tau)
        if out is not None:
            return out
    return _forward_dynamics(model, q, qd, tau, gravity, kernel, f_tool=f_tool, tool=tool, f_ext=f_ext)


@dask_blocks
def _forward_dynamics(model, q, qd, tau, gravity=None, kernel=None, *, f_tool=None, tool=None, f_ext=None):
    """`forward_dynamics` past its fast path: the checked call, lazy on dask arrays."""
    return _wrenched("fd", model, gravity, kernel, dict(q=q, qd=qd, tau=tau), f_tool, f_ext, tool)


def compile_kernels(model: Model, kinds: Iterable[str] | None = None,
                    dtype: DTypeLike = np.float64) -> dict[str, dict[str, Any]]:
    """Build, or load from the disk cache, the compiled kernels of ``kinds`` (kernel kinds of `rne.algorithms.KINDS`).

    The engine of `rne.compile` (`rne.runtime.compile`, which also takes the
    public names and ``'simulate'``): per kind ``{'seconds', 'cached'}``;
    RuntimeError when the compiled tier is off.
    """
    import time

    if type(model) is not Model:
        raise TypeError(f"model must be an rne.Model, got {type(model).__name__}")
    if not cache.TIER:
        raise RuntimeError("the compiled tier is off: " + ("RNE_BACKEND=numpy is set" if policy.BACKEND == "numpy"
                                                           else "numba is not installed (pip install 'rne[fast]')"))
    dtype = np.dtype(dtype)
    if dtype not in (np.float64, np.float32):
        raise ValueError(f"dtype must be float64 or float32, got {dtype}")
    names = list(KINDS) if kinds is None else [kinds] if isinstance(kinds, str) else list(kinds)
    store, out = cache.of(model), {}
    for kind in names:
        if kind not in KINDS:
            raise ValueError(f"kinds: unknown kind {kind!r}; known: {sorted(KINDS)}")
        t0 = time.perf_counter()
        comp = store.compiled(kind, dtype, force=True)
        out[kind] = {"seconds": time.perf_counter() - t0, "cached": comp.cached}
    return out


@dask_blocks
def friction_torques(model: Model, qd: ArrayLike) -> FloatArray:
    """Joint friction ``F(qd) = viscous qd + coulomb sign(qd)``.

    The Coulomb magnitude is ``coulomb[:, 0]`` for ``qd > 0`` and
    ``coulomb[:, 1]`` for ``qd < 0``; zero at ``qd = 0``.  ``F`` is the torque
    the joint's actuator spends on friction (it enters ``rnea`` with a plus
    sign, and acts on the arm as ``-F``), so it dissipates energy:
    ``qd . F(qd) >= 0``.

    Parameters
    ----------
    model : Model
    qd : array_like, shape (..., n)
        Joint velocities [rad/s or m/s].

    Returns
    -------
    F : ndarray, shape (..., n)
        Friction torques [N m or N].
    """
    b = Batch(model, qd=qd)
    c = model.constants
    return b.joints(chunked(lambda v: stack(friction(c, v, ROWS), v.shape[-1], b.dtype), b["qd"]))


@dask_blocks
def coriolis_matrix(model: Model, q: ArrayLike, qd: ArrayLike) -> FloatArray:
    """Coriolis and centrifugal matrix ``C(q, qd)``.

    Built from the body Jacobians (Spong's form)::

        C = sum_k  m_k Jv_k^T dJv_k/dt + Jw_k^T (I_k dJw_k/dt + [w_k]x I_k Jw_k)

    so that ``C qd`` is the velocity term of ``rnea`` and ``dM/dt - 2 C`` is
    skew-symmetric (Craig ex. 6.17).  ``C`` is not unique; this one need not
    equal Pinocchio's entry by entry.  Cost grows as ``n^3``.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)

    Returns
    -------
    C : ndarray, shape (..., n, n)
        [kg m^2/s and the matching units for prismatic joints]
    """
    b = Batch(model, q=q, qd=qd)
    c, n = model.constants, model.n

    def run(q, qd):
        C = coriolis(c, world_frames(c, joint_transforms(c, q, ROWS)), qd)
        return stack([x for row in C for x in row], q.shape[-1], b.dtype)

    return b.matrix(chunked(run, b["q"], b["qd"]).reshape(n, n, b.size))


@dask_blocks
def energy(model: Model, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Kinetic and potential energy.

    Parameters
    ----------
    model : Model
    q, qd : array_like, shape (..., n)

    Returns
    -------
    kinetic : ndarray, shape (...)
        ``qd^T M qd / 2`` [J], armature included.
    potential : ndarray, shape (...)
        ``-sum_k m_k g . c_k`` [J], zero at the base origin.
    """
    b = Batch(model, q=q, qd=qd)
    c = model.constants

    def run(q, qd):
        X = joint_transforms(c, q, ROWS)
        return stack(_energy(c, X, world_frames(c, X), qd, c.gravity), q.shape[-1], b.dtype)

    kinetic, potential = chunked(run, b["q"], b["qd"])
    return kinetic.reshape(b.shape), potential.reshape(b.shape)

