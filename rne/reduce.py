"""Reduced models: lock joints (weld bodies to their parents), keep a tip chain.

The implementation of `Model.reduced`.  A locked body is welded to its parent
in the configuration given: its mass properties are added to the parent's
(parallel-axis theorem, Craig eq. 6.25), its children and named frames are
re-attached to the parent with the locked joint's transform folded in.  This is
what Pinocchio's ``buildReducedModel`` does with spatial inertias.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from .inertia import parallel_axis

if TYPE_CHECKING:
    from .model import Model

__all__ = ["reduced", "combine_inertia"]


def combine_inertia(m1: float, c1: NDArray[np.float64], I1: NDArray[np.float64], m2: float, c2: NDArray[np.float64],
                    I2: NDArray[np.float64]) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Mass, centre of mass and inertia about it of two bodies welded together.

    Parameters
    ----------
    m1, m2 : float
        Masses [kg].
    c1, c2 : ndarray, shape (3,)
        Centres of mass in one common frame [m].
    I1, I2 : ndarray, shape (3, 3)
        Inertias about the respective centres of mass, common axes [kg m^2].

    Returns
    -------
    m : float
    c : ndarray, shape (3,)
    I : ndarray, shape (3, 3)
        About ``c``.
    """
    m = m1 + m2
    if m == 0:
        return 0.0, np.zeros(3), I1 + I2
    c = (m1 * c1 + m2 * c2) / m
    return m, c, parallel_axis(I1, m1, c1 - c) + parallel_axis(I2, m2, c2 - c)


def reduced(model: Model, lock: Mapping[int | str, float] | Sequence[int | str] | None = None,
            tip: int | str | Sequence[int | str] | None = None, drop: bool = False) -> Model:
    """See `Model.reduced`."""
    n = model.n
    if lock is None:
        lock = {}
    elif not isinstance(lock, dict):
        if isinstance(lock, (str, int, np.integer)):
            lock = [lock]
        lock = {key: 0.0 for key in lock}
    value = np.zeros(n)
    locked = np.zeros(n, bool)
    for key, v in lock.items():
        i = model.joint_index(key, "lock")
        v = np.asarray(v, dtype=float)
        if v.shape != () or not np.isfinite(v):
            raise ValueError(f"lock: the value of joint {model.joint_names[i]!r} must be a finite number, got {v!r}")
        locked[i], value[i] = True, float(v)
        lo, hi = model.qlim[i]
        if lo < hi and not lo <= value[i] <= hi:                 # lo == hi: no range given (URDF limits 0, 0)
            unit = "m" if model.prismatic[i] else "rad"
            warnings.warn(f"lock: joint {model.joint_names[i]!r} locked at {value[i]:g} {unit}, outside its "
                          f"limits [{lo:g}, {hi:g}] {unit}", UserWarning, stacklevel=3)
    on_path = np.ones(n, bool)
    if tip is not None:
        tips = [tip] if isinstance(tip, (str, int, np.integer)) else list(tip)
        on_path[:] = False
        for t in tips:
            body = model.link_frame(t)[0]
            if body < 0:
                raise ValueError(f"tip: {t!r} is the base frame, which no joint moves; tips are link frames "
                                 f"1..{n} (frame i is carried by joint i - 1) or link/frame names")
            on_path[list(model.ancestors(body))] = True
        locked |= ~on_path
    elif drop:
        raise ValueError("drop=True needs a tip: it discards the bodies off the tip chains")
    dropped = ~on_path if drop else np.zeros(n, bool)
    if np.all(locked):
        raise ValueError("reduced(): every joint would be locked; keep at least one")

    parent = list(model.parent)
    placement = [P.copy() for P in model.placement]
    mass, com, inertia = list(model.mass), [c.copy() for c in model.com], [I.copy() for I in model.inertia]
    frames = dict(model.frames)
    for i in range(n):
        frames.setdefault(model.link_names[i], (i, model.frame[i]))
    for j in range(n - 1, -1, -1):
        if not locked[j]:
            continue
        lam = parent[j]
        if dropped[j]:
            frames = {k: v for k, v in frames.items() if v[0] != j}
            continue
        T = placement[j].copy()
        if model.prismatic[j]:
            T[:3, 3] += T[:3, 2] * value[j]
        else:
            c, s = np.cos(value[j]), np.sin(value[j])
            T[:3, :2] = T[:3, :2] @ np.array([[c, -s], [s, c]])
        R, p = T[:3, :3], T[:3, 3]
        for c in range(j + 1, n):
            if parent[c] == j:
                parent[c], placement[c] = lam, T @ placement[c]
        frames = {k: ((lam, T @ pose) if b == j else (b, pose)) for k, (b, pose) in frames.items()}
        if lam >= 0:
            mass[lam], com[lam], inertia[lam] = combine_inertia(
                mass[lam], com[lam], inertia[lam], mass[j], R @ com[j] + p, R @ inertia[j] @ R.T)
    keep = np.flatnonzero(~locked)
    new = {-1: -1, **{int(j): k for k, j in enumerate(keep)}}
    names = [model.link_names[j] for j in keep]
    frames = {k: (new[b], pose) for k, (b, pose) in frames.items()
              if k not in names and (b in new)}
    pick = lambda a: np.asarray(a)[keep]  # noqa: E731
    return type(model)(
        parent=np.array([new[parent[j]] for j in keep]),
        prismatic=pick(model.prismatic),
        placement=pick(placement),
        frame=pick(model.frame),
        mass=pick(mass),
        com=pick(com),
        inertia=pick(inertia),
        armature=pick(model.armature),
        gear_ratio=pick(model.gear_ratio),
        viscous=pick(model.viscous),
        coulomb=pick(model.coulomb),
        qlim=pick(model.qlim),
        gravity=model.gravity,
        joint_names=[model.joint_names[j] for j in keep],
        link_names=names,
        frames=frames,
        name=model.name,
        check_inertia=model.check_inertia,
    )
