"""Closed-form dynamics by Newton-Euler or Lagrange, split into Craig's form."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Mapping, Protocol, Sequence, cast

import sympy as sp
from numpy.typing import ArrayLike, NDArray

from ..algorithms.kinematics import frame_velocities, joint_transforms, world_frames
from ..algorithms.rnea import friction, newton_euler
from ..cartesian import parse_axes
from ..model import Link
from .numbers import SYMPY, constants, vec3
from .simplify import abbreviate, exact, tidy, tidy_ratio

if TYPE_CHECKING:
    import numpy as np

    from ..model import Constants

__all__ = ["g", "derive", "Dynamics", "Cartesian", "to_function", "newton_euler_steps", "Steps"]

class Lambdified(Protocol):
    """The type of `Dynamics.lambdify`'s functions: ``f(q, qd, qdd, *params)``, and ``f.params``."""

    params: tuple[sp.Symbol, ...]

    def __call__(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
                 *args: float) -> NDArray[np.float64]: ...


_CONVENTIONS = ("mdh", "dh")
_METHODS = ("newton_euler", "lagrange")
#: The default gravity symbol (positive): ``gravity=(0, -g, 0)``.
g = sp.Symbol("g", positive=True)


def _book_symbols(q, qd, qdd, revolute):
    """``{q1: θ1, qd1: θ̇1, qdd1: θ̈1, ...}``; a sliding joint's variable is ``d_i``."""
    out = {}
    for i, r in enumerate(revolute):
        base = f"θ{i + 1}" if r else f"d{i + 1}"
        out[q[i]] = sp.Symbol(base)
        out[qd[i]] = sp.Symbol(base[0] + "\u0307" + base[1:])
        out[qdd[i]] = sp.Symbol(base[0] + "\u0308" + base[1:])
    return out


def _arm(links, convention, gravity):
    """Checked links -> (constants, q, qd, qdd, gravity) of a symbolic arm."""
    if convention not in _CONVENTIONS:
        raise ValueError(f"convention must be 'mdh' or 'dh', got {convention!r}")
    gravity = vec3((0, -g, 0) if gravity is None else gravity, "gravity")
    c = constants(links, convention, gravity)
    q = sp.symbols(f"q1:{c.n + 1}", real=True)
    qd = sp.symbols(f"qd1:{c.n + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{c.n + 1}", real=True)
    return c, q, qd, qdd, gravity


def _lagrange(c, X, q, qd, qdd, gravity):
    """Rigid-body torques by Lagrange's equations (Craig sec. 6.8, eqs. 6.69, 6.74, 6.76).

    The kinetic and potential energies from the forward kinematics; the
    centres of mass' velocities by differentiating their positions.
    """
    frames = world_frames(c, X)
    w, _ = frame_velocities(c, frames, qd)
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    k, u = sp.S.Zero, sp.S.Zero
    for i, (R, o) in enumerate(frames):
        R = sp.Matrix(R)
        pc = sp.Matrix(o) + R * sp.Matrix(c.com[i])
        vc = pc.jacobian(qv) * qdv
        wb = R.T * sp.Matrix(w[i])                                              # body axes
        k += c.mass[i] * vc.dot(vc) / 2 + (wb.T * sp.Matrix(c.Ic[i]) * wb)[0] / 2   # 6.69
        u -= c.mass[i] * sp.Matrix(gravity).dot(pc)                                   # 6.74
    lag = sp.expand(exact(k - u))
    tau = []
    for i in range(len(q)):
        dl = sp.diff(lag, qd[i])
        ddt = sum(sp.diff(dl, q[j]) * qd[j] + sp.diff(dl, qd[j]) * qdd[j] for j in range(len(q)))
        tau.append(sp.expand(ddt - sp.diff(lag, q[i])))                                # 6.76
    return tau


class Dynamics:
    """The closed-form dynamics of a serial arm (made by `derive`).

    Attributes
    ----------
    q, qd, qdd : tuple of Symbol
        Joint positions, velocities and accelerations ``q1..qn, qd1..qdn, qdd1..qddn``.
    tau : Matrix, shape (n, 1)
        ``M qdd + V + G + F``.
    M : Matrix, shape (n, n)
        Mass matrix, armature ``gear_ratio**2 * armature`` on the diagonal.
    V : Matrix, shape (n, 1)
        Centrifugal and Coriolis terms ``V(q, qd) = C qd``.
    G : Matrix, shape (n, 1)
        Gravity terms.
    F : Matrix, shape (n, 1)
        Friction ``viscous*qd + coulomb*sign(qd)`` (a Piecewise for an asymmetric pair).
    C : Matrix, shape (n, n)
        Coriolis matrix from the Christoffel symbols of ``M`` (computed on first use).
    gravity : Matrix, shape (3, 1)
    method, convention : str
    seconds : float
        Time the derivation took.
    """

    def __init__(self, q: tuple[sp.Symbol, ...], qd: tuple[sp.Symbol, ...], qdd: tuple[sp.Symbol, ...], M: sp.Matrix,
                 V: sp.Matrix, G: sp.Matrix, F: sp.Matrix, gravity: sp.Matrix, constants: Constants, method: str,
                 convention: str, simplify: bool, seconds: float) -> None:
        self.q, self.qd, self.qdd = q, qd, qdd
        self.M, self.V, self.G, self.F = M, V, G, F
        self.gravity, self.method, self.convention = gravity, method, convention
        self._constants, self._simplify, self._C = constants, simplify, None
        self.seconds = seconds
        self.tau = M * sp.Matrix(qdd) + V + G + F

    @property
    def n(self) -> int:
        return len(self.q)

    @property
    def C(self) -> sp.Matrix:
        """Coriolis matrix ``C_ij = sum_k c_ijk qd_k`` (Christoffel symbols of ``M``)."""
        if self._C is None:
            n, M, q, qd = self.n, self.M, self.q, self.qd
            dM = [M.diff(qk) for qk in q]
            C = sp.zeros(n, n)
            for i in range(n):
                for j in range(n):
                    C[i, j] = sum((dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[k] for k in range(n)) / 2
            self._C = C.applyfunc(lambda e: tidy(e, set(qd))) if self._simplify else C
        return self._C

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        """The free symbols other than q, qd, qdd, sorted by name."""
        own = set(self.q) | set(self.qd) | set(self.qdd)
        return tuple(sorted(self.tau.free_symbols - own, key=str))

    def abbreviate(self, expr: Any = None) -> Any:
        """``expr`` (default ``tau``) in Craig's notation c1, s12, ..."""
        return abbreviate(self.tau if expr is None else expr, self.q)

    def book_symbols(self) -> dict[sp.Symbol, sp.Symbol]:
        """Craig's names of the joint variables, ``{q1: θ1, qd1: θ̇1, qdd1: θ̈1, ...}``.

        A sliding joint's variable is ``d_i`` (``d2, ḋ2, d̈2``).
        """
        return _book_symbols(self.q, self.qd, self.qdd, self._constants.revolute)

    def pretty(self, what: str = "tau", book: bool = True) -> str:
        """Craig-style text, one line per entry: ``tau1 = ...`` with c1, s12, ...

        Parameters
        ----------
        what : {'tau', 'M', 'V', 'G', 'F', 'C'}
        book : bool
            Also write the joint variables as in the book (``θ1, θ̇1, θ̈1, d2``);
            False keeps ``q1, qd1, qdd1``.
        """
        if what not in ("tau", "M", "V", "G", "F", "C"):
            raise ValueError(f"what must be one of tau, M, V, G, F, C; got {what!r}")
        X = self.abbreviate(getattr(self, what))
        if book:
            X = X.xreplace(self.book_symbols())
        lines = []
        for i in range(X.rows):
            for j in range(X.cols):
                name = f"{what}{i + 1}" if X.cols == 1 else f"{what}{i + 1}{j + 1}"
                lines.append(f"{name} = {X[i, j]}")
        return "\n".join(lines)

    def lambdify(self, what: str = "tau", values: Mapping[Any, float] | None = None) -> Lambdified:
        """A fast NumPy function of the derived expressions.

        Parameters
        ----------
        what : {'tau', 'M', 'V', 'G', 'F', 'C'}
        values : dict, optional
            Numbers for the parameters (``{m1: 2.0, l1: 0.5, g: 9.81}``).

        Returns
        -------
        function
            ``f(q, qd, qdd, *params)`` with ``q, qd, qdd`` of shape ``(..., n)``
            and the remaining parameters in the order of ``f.params``; returns
            shape ``(..., n)`` for vectors and ``(..., n, n)`` for matrices.
            Unused arguments are accepted and ignored (``M`` ignores ``qd``).
        """
        import numpy as np

        if what not in ("tau", "M", "V", "G", "F", "C"):
            raise ValueError(f"what must be one of tau, M, V, G, F, C; got {what!r}")
        X = getattr(self, what)
        if values:
            X = X.xreplace({sp.sympify(k): sp.sympify(v) for k, v in values.items()})
        own = set(self.q) | set(self.qd) | set(self.qdd)
        params = tuple(sorted(X.free_symbols - own, key=str))
        shape = X.shape if X.cols > 1 else (X.rows,)
        raw = sp.lambdify([*self.q, *self.qd, *self.qdd, *params], list(X), modules="numpy", cse=True)
        n = self.n

        def f(q, qd=None, qdd=None, *args):
            q = np.asarray(q, dtype=float)
            qd = np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float)
            qdd = np.zeros_like(q) if qdd is None else np.asarray(qdd, dtype=float)
            if len(args) != len(params):
                raise TypeError(f"expected {len(params)} parameters {params}, got {len(args)}")
            for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
                if a.shape[-1:] != (n,):
                    raise ValueError(f"{name} must have shape (..., {n}), got {a.shape}")
            batch = np.broadcast_shapes(q.shape, qd.shape, qdd.shape)[:-1]
            cols = [a[..., i] for a in (q, qd, qdd) for i in range(n)]
            out = [np.broadcast_to(np.asarray(v, dtype=float), batch) for v in raw(*cols, *args)]
            return np.stack(out, axis=-1).reshape(batch + shape)

        f.params = params  # type: ignore[attr-defined]
        f.__doc__ = f"{what}(q, qd, qdd, *{[str(p) for p in params]}) from rne.symbolic"
        return cast(Lambdified, f)

    def cartesian(self, frame: int = 0, axes: str | Sequence[str] = "xy", tool: ArrayLike | None = None,
                  simplify: bool | None = None) -> Cartesian:
        """Cartesian-space dynamics (Craig eqs. 6.99-6.101).

        ``Mx = J^-T M J^-1``, ``Vx = J^-T (V - M J^-1 Jd qd)``, ``Gx = J^-T G``
        (and ``Fx = J^-T F``), with ``J`` the Jacobian of the tool point written
        in frame ``{frame}`` and ``Jd`` its time derivative (as in Craig's
        examples, the derivative of that matrix's entries).

        Parameters
        ----------
        frame : int
            ``0`` for the base frame, ``k`` in ``1..n`` for link frame {k}.
        axes : str or sequence of str
            The rows kept, from ``x, y, z`` (velocity of the tool point) and
            ``rx, ry, rz`` (angular velocity), e.g. ``"xy"`` for a planar 2R,
            ``("x", "y", "rz")``; as many rows as joints.
        tool : sequence of 3, optional
            Tool point in the last link frame (e.g. ``(l2, 0, 0)`` for the tip
            of the sec. 6.7 arm, Craig's frame {3}); default its origin.
        simplify : bool, optional
            Simplify the results; default as in `derive`.

        Returns
        -------
        Cartesian
            With ``Mx, Vx, Gx, Fx, J, Jd``.
        """
        simplify = self._simplify if simplify is None else bool(simplify)
        rows = parse_axes(axes, self.n)
        if len(rows) != self.n:
            raise ValueError(f"axes must pick {self.n} rows (one per joint), got {len(rows)} from {axes!r}")
        if isinstance(frame, bool) or not isinstance(frame, int) or not 0 <= frame <= self.n:
            raise ValueError(f"frame must be an int in 0..{self.n}, got {frame!r}")
        c = self._constants
        mat = lambda x: exact(sp.Matrix(x))  # noqa: E731  (plain 0.0 / 1.0 entries written exactly)
        frames = [(mat(R), mat(o)) for R, o in world_frames(c, joint_transforms(c, self.q, SYMPY))]
        (R_last, o_last), (Rl, pl) = frames[-1], c.frame[-1]
        tip = sp.Matrix(vec3((0, 0, 0) if tool is None else tool, "tool"))
        p = o_last + R_last * (mat(pl) + mat(Rl) * tip)
        Jv = p.jacobian(sp.Matrix(self.q))
        Jw = sp.zeros(3, self.n)
        for j, (R, _) in enumerate(frames):
            if c.revolute[j]:
                Jw[:, j] = R[:, 2]
        J6 = Jv.col_join(Jw)
        if frame:
            Rk = (frames[frame - 1][0] * mat(c.frame[frame - 1][0])).T
            J6 = sp.diag(Rk, Rk) * J6
        J = sp.Matrix([list(J6.row(r)) for r in rows]).applyfunc(sp.trigsimp)
        Jd = sum((J.diff(qk) * qdk for qk, qdk in zip(self.q, self.qd)), sp.zeros(self.n, self.n))
        det = sp.trigsimp(sp.factor(J.det()))
        if det == 0:
            raise ValueError(f"the Jacobian rows {axes!r} are singular everywhere; pick other axes")
        adj = J.adjugate()                                     # J^-1 = adj / det
        qdv = sp.Matrix(self.qd)
        parts = dict(
            Mx=(adj.T * self.M * adj, det**2),                                      # 6.99
            Vx=(adj.T * (det * self.V - self.M * adj * Jd * qdv), det**2),          # 6.100
            Gx=(adj.T * self.G, det),                                               # 6.101
            Fx=(adj.T * self.F, det))
        motion = set(self.qd) | set(self.gravity.free_symbols)
        out = {}
        for key, (num, den) in parts.items():
            out[key] = num.applyfunc(lambda e: tidy_ratio(e, den, motion) if simplify else e / den)
        return Cartesian(out["Mx"], out["Vx"], out["Gx"], out["Fx"], J, Jd, frame, tuple(rows))

    def __repr__(self) -> str:
        kinds = "".join("R" if r else "P" for r in self._constants.revolute)
        return f"Dynamics(n={self.n}, joints={kinds!r}, method={self.method!r}, convention={self.convention!r})"




@dataclass
class Cartesian:
    """Craig's Cartesian-space dynamics ``F = Mx xdd + Vx + Gx (+ Fx)``, eqs. 6.99-6.101."""

    Mx: sp.Matrix
    Vx: sp.Matrix
    Gx: sp.Matrix
    Fx: sp.Matrix
    J: sp.Matrix
    Jd: sp.Matrix
    frame: int
    rows: tuple[int, ...]


def derive(links: Sequence[Link], convention: Literal["mdh", "dh"] = "mdh",
           gravity: ArrayLike | Sequence[Any] | None = None,
           method: Literal["newton_euler", "lagrange"] = "newton_euler", simplify: bool = True) -> Dynamics:
    """The dynamic equations of a serial arm in closed form.

    The same algorithms as the numeric path, run on sympy expressions: Craig's
    recursive Newton-Euler (`rne.algorithms.rnea`, eqs. 6.45-6.53) or
    Lagrange's equations on the energies of the forward kinematics (sec. 6.8);
    the torques are then split into Craig's state-space form (eq. 6.59 with
    friction)::

        tau = M(q) qdd + V(q, qd) + G(q) + F(qd)

    with ``M = d tau / d qdd``, ``G`` the torques at rest and ``V`` the rest.

    Parameters
    ----------
    links : sequence of rne.Link
        DH rows and dynamic data; any field may be a sympy expression
        (``l1``, ``m1``, ``Izz1``, ``v1`` ...).  ``com`` and ``inertia`` (about
        the COM) are in the link frame, as for `rne.Model`.
    convention : {'mdh', 'dh'}
        Craig's modified DH (row ``i = (alpha_{i-1}, a_{i-1}, d_i, theta_i)``) or
        standard DH (row ``i = (d_i, theta_i, a_i, alpha_i)``).
    gravity : sequence of 3, optional
        Gravity acceleration in frame {0}; default ``(0, -g, 0)`` with the symbol
        ``g = symbolic.g`` (positive; along -Y0, as in Craig sec. 6.7).
    method : {'newton_euler', 'lagrange'}
    simplify : bool
        Trig-simplify each coefficient of ``M, V, G`` (default).  Turn off for
        arms beyond about four joints.

    Returns
    -------
    Dynamics
    """
    t0 = time.perf_counter()
    if method not in _METHODS:
        raise ValueError(f"method must be 'newton_euler' or 'lagrange', got {method!r}")
    c, q, qd, qdd, gravity = _arm(links, convention, gravity)
    X = joint_transforms(c, q, SYMPY)
    if method == "newton_euler":
        rigid = newton_euler(c, X, qd, qdd, gravity)
    else:
        rigid = _lagrange(c, X, q, qd, qdd, gravity)
    rigid = sp.Matrix([exact(sp.expand(t) if simplify else t) for t in rigid])
    M = rigid.jacobian(sp.Matrix(qdd)) + sp.diag(*c.armature)
    at_rest = {**{v: 0 for v in qd}, **{a: 0 for a in qdd}}
    G = rigid.xreplace(at_rest)
    V = rigid.xreplace({a: 0 for a in qdd}) - G
    F = sp.Matrix(friction(c, qd, SYMPY))
    if simplify:
        motion = set(qd) | set(qdd) | set().union(*(sp.sympify(x).free_symbols for x in gravity))
        M, V, G = (X.applyfunc(lambda e: tidy(e, motion)) for X in (M, V.applyfunc(sp.expand), G))
    return Dynamics(q, qd, qdd, M, V, G, F, sp.Matrix(gravity), c, method, convention, simplify,
                    time.perf_counter() - t0)


def to_function(dyn: Dynamics, what: str = "tau", values: Mapping[Any, float] | None = None) -> Lambdified:
    """``dyn.lambdify(what, values)``: a fast NumPy function (see `Dynamics.lambdify`)."""
    if not isinstance(dyn, Dynamics):
        raise TypeError(f"dyn must be a Dynamics from derive(), got {type(dyn).__name__}")
    return dyn.lambdify(what, values)


# ------------------------------------------------------------ the procedure
@dataclass
class Steps:
    """Craig's recursive Newton-Euler procedure in symbols, step by step (made by `newton_euler_steps`).

    Attributes
    ----------
    q, qd, qdd : tuple of Symbol
        Joint variables, as in `derive`.
    outward : list of dict
        Per link ``i = 1..n`` (list index ``i - 1``), the outward iteration in
        frame {i}: ``w`` (6.45), ``wd`` (6.46), ``vd`` (6.47: the frame origin's
        acceleration, gravity included as a base acceleration), ``vcd`` (6.48:
        the centre of mass), ``F`` (6.49) and ``N`` (6.50: about the centre of
        mass); each a sympy Matrix (3, 1).
    inward : list of dict
        Per link ``i = 1..n``, the inward iteration in frame {i}: ``f`` (6.51),
        ``n`` (6.52), each a Matrix (3, 1), and ``tau`` (6.53).
    tau : Matrix, shape (n, 1)
        The joint torques (rigid bodies: no friction, no armature).
    prismatic : tuple of bool
    """

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]
    outward: list[dict[str, sp.Matrix]]
    inward: list[dict[str, Any]]
    tau: sp.Matrix
    prismatic: tuple[bool, ...]

    def book_symbols(self) -> dict[sp.Symbol, sp.Symbol]:
        """``{q1: θ1, qd1: θ̇1, ...}`` (``d_i`` for a sliding joint), as `Dynamics.book_symbols`."""
        return _book_symbols(self.q, self.qd, self.qdd, [not p for p in self.prismatic])

    def pretty(self) -> str:
        """The procedure as text, one line per equation, in Craig's notation."""
        book = self.book_symbols()

        def show(x):
            x = sp.Matrix(x).applyfunc(lambda e: sp.factor_terms(sp.trigsimp(e)))
            return str(list(abbreviate(x, self.q).xreplace(book)))

        lines = ["Outward iteration, i = 1..n (Craig 6.45-6.50), in frame {i}:"]
        names = dict(w="ω", wd="ω̇", vd="v̇", vcd="v̇_C", F="F", N="N")
        for i, step in enumerate(self.outward, start=1):
            for key, label in names.items():
                lines.append(f"  ^{i}{label}{i} = {show(step[key])}")
        lines.append("Inward iteration, i = n..1 (Craig 6.51-6.53), in frame {i}:")
        for i in range(len(self.inward), 0, -1):
            step = self.inward[i - 1]
            lines.append(f"  ^{i}f{i} = {show(step['f'])}")
            lines.append(f"  ^{i}n{i} = {show(step['n'])}")
            tau = sp.factor_terms(sp.trigsimp(step["tau"]))
            lines.append(f"  tau{i} = {abbreviate(tau, self.q).xreplace(book)}")
        return "\n".join(lines)


def newton_euler_steps(links: Sequence[Link], convention: Literal["mdh", "dh"] = "mdh",
                       gravity: ArrayLike | Sequence[Any] | None = None) -> Steps:
    """Craig's recursive Newton-Euler procedure (sec. 6.5), every step in symbols.

    The very recursion `derive` uses (`rne.algorithms.rnea.newton_euler`),
    with its intermediate quantities kept: what a worked example by hand shows
    (Craig Example 6.6, exercise 6.15).  The centre-of-mass acceleration
    ``vcd`` (6.48) and the moment about the centre of mass ``N`` (6.50) are
    written from the recorded quantities.

    Parameters
    ----------
    links : sequence of rne.Link
        As in `derive`.
    convention : {'mdh', 'dh'}
    gravity : sequence of 3, optional
        Default ``(0, -g, 0)``.

    Returns
    -------
    Steps
    """
    c, q, qd, qdd, gravity = _arm(links, convention, gravity)
    record: list[Any] = []
    tau = newton_euler(c, joint_transforms(c, q, SYMPY), qd, qdd, gravity, record=record)
    ex = lambda v: sp.Matrix([exact(sp.expand(x)) for x in v])  # noqa: E731
    outward, inward = [], []
    for i, r in enumerate(record):
        com = c.com[i]
        vcd = r["wd"].cross(com) + r["w"].cross(r["w"].cross(com)) + r["vd"]               # 6.48
        outward.append(dict(w=ex(r["w"]), wd=ex(r["wd"]), vd=ex(r["vd"]), vcd=ex(vcd), F=ex(r["F"]),
                            N=ex(r["N"] - com.cross(r["F"]))))                            # about the centre of mass
        inward.append(dict(f=ex(r["f"]), n=ex(r["n"]), tau=exact(sp.expand(tau[i]))))
    return Steps(q, qd, qdd, outward, inward, sp.Matrix([x["tau"] for x in inward]),
                 tuple(not r for r in c.revolute))
