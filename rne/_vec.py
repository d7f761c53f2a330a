"""3-vectors and 3x3 matrices as tuples of scalars, for every number type.

Every algorithm of `rne` is written once over *scalars*: a scalar may be a
Python float (one state), a NumPy row of shape ``(N,)`` (a batch, one row per
component: the structure-of-arrays layout that beats ``np.cross`` / ``einsum``
on tiny axes), a traced symbol (`rne.codegen`), a sympy expression
(`rne.symbolic`), a dual number (derivatives) or a linear form in the inertial
parameters (the regressor).  A vector is a `Vec` of three scalars; a matrix is
a tuple of three row tuples.

The helpers `mul`, `add` and `sub` fold plain-number zeros and ones
(``0 x = 0``, ``1 x = x``, ``x + 0 = x``), so a model's zero twists, zero
centre-of-mass coordinates, point masses and resting joints cost nothing on
any number type: *model only what a scene needs*.
"""

from __future__ import annotations

__all__ = ["Vec", "ZERO", "Z", "IDENTITY", "mul", "add", "sub", "div", "lin", "is_plain", "mat_vec", "mat_t_vec",
           "transpose", "mat_mat", "congruence", "gyroscopic", "rot_x", "rot_z", "compose"]

_PLAIN = (float, int)


def is_plain(x):
    """``x`` is a plain Python number (a model constant, not a variable)."""
    return type(x) in _PLAIN


def mul(a, b):
    """``a * b`` with plain zeros and (minus) ones folded."""
    if type(a) in _PLAIN:
        if a == 0:
            return 0.0
        if a == 1:
            return b
        if a == -1:
            return -b
    if type(b) in _PLAIN:
        if b == 0:
            return 0.0
        if b == 1:
            return a
        if b == -1:
            return -a
    return a * b


def add(a, b):
    """``a + b`` with plain zeros folded."""
    if type(a) in _PLAIN and a == 0:
        return b
    if type(b) in _PLAIN and b == 0:
        return a
    return a + b


def sub(a, b):
    """``a - b`` with plain zeros folded."""
    if type(b) in _PLAIN and b == 0:
        return a
    if type(a) in _PLAIN and a == 0:
        return -b
    return a - b


def div(a, b):
    """``a / b`` with a plain zero numerator folded."""
    if type(a) in _PLAIN and a == 0:
        return 0.0
    return a / b


def lin(coef, v):
    """``sum_j coef[j] v[j]``, zero terms skipped."""
    out = 0.0
    for c, x in zip(coef, v):
        out = add(out, mul(c, x))
    return out


class Vec(tuple):
    """A 3-vector ``(x, y, z)`` of scalars: ``+``, ``-``, `cross`, `dot`, `scale`.

    Scaling is a method, never ``*``, so that NumPy rows and vectors do not mix
    by broadcasting.
    """

    __slots__ = ()
    __array_ufunc__ = None           # NumPy defers to Vec's operators

    def __new__(cls, x, y, z):
        return tuple.__new__(cls, (x, y, z))

    def __add__(self, o):
        return Vec(add(self[0], o[0]), add(self[1], o[1]), add(self[2], o[2]))

    def __sub__(self, o):
        return Vec(sub(self[0], o[0]), sub(self[1], o[1]), sub(self[2], o[2]))

    def __neg__(self):
        return Vec(-self[0], -self[1], -self[2])

    def __mul__(self, o):
        raise TypeError("use Vec.scale(s) to scale a vector")

    __rmul__ = __mul__

    def scale(self, s):
        """``s v`` for a scalar ``s``."""
        return Vec(mul(s, self[0]), mul(s, self[1]), mul(s, self[2]))

    def cross(self, o):
        """``self x o``."""
        a, b = self, o
        return Vec(sub(mul(a[1], b[2]), mul(a[2], b[1])),
                   sub(mul(a[2], b[0]), mul(a[0], b[2])),
                   sub(mul(a[0], b[1]), mul(a[1], b[0])))

    def dot(self, o):
        """``self . o`` (a scalar)."""
        return lin(self, o)


ZERO = Vec(0.0, 0.0, 0.0)
#: The joint axis of every joint frame (Craig's ``^i Z_i``).
Z = Vec(0.0, 0.0, 1.0)


def mat_vec(R, v):
    """``R v`` for a 3x3 matrix ``R`` (rows of scalars)."""
    return Vec(lin(R[0], v), lin(R[1], v), lin(R[2], v))


def mat_t_vec(R, v):
    """``R^T v``."""
    return Vec(lin((R[0][0], R[1][0], R[2][0]), v), lin((R[0][1], R[1][1], R[2][1]), v),
               lin((R[0][2], R[1][2], R[2][2]), v))


def transpose(A):
    """``A^T`` of a 3x3 matrix."""
    return tuple(tuple(A[j][i] for j in range(3)) for i in range(3))


def mat_mat(A, B):
    """``A B`` of 3x3 matrices."""
    Bt = transpose(B)
    return tuple(tuple(lin(A[i], Bt[j]) for j in range(3)) for i in range(3))


def congruence(R, S):
    """``R S R^T`` of a symmetric 3x3 ``S`` (the upper triangle is computed)."""
    RS = mat_mat(R, S)
    U = {(i, j): lin(RS[i], R[j]) for i in range(3) for j in range(i, 3)}
    return tuple(tuple(U[min(i, j), max(i, j)] for j in range(3)) for i in range(3))


def rot_x(a, num):
    """``Rx(a)``, with ``num``'s trigonometric functions."""
    c, s = num.cos(a), num.sin(a)
    return ((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c))


def rot_z(a, num):
    """``Rz(a)``."""
    c, s = num.cos(a), num.sin(a)
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def compose(A, B):
    """``A B`` of poses ``(R, p)``: ``(R_A R_B, R_A p_B + p_A)``."""
    return mat_mat(A[0], B[0]), mat_vec(A[0], B[1]) + A[1]


def gyroscopic(I, w):
    """``w x (I w)`` for a symmetric 3x3 ``I``, from the products of ``w``'s components.

    For a diagonal ``I`` these are Euler's equations, ``((Izz - Iyy) wy wz, ...)``:
    six products instead of twelve.
    """
    a, b, c, d, e, f = I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]
    x, y, z = w
    xy, yz, xz = mul(x, y), mul(y, z), mul(x, z)
    xx, yy, zz = mul(x, x), mul(y, y), mul(z, z)
    return Vec(add(add(mul(sub(c, b), yz), mul(e, xy)), sub(mul(f, sub(yy, zz)), mul(d, xz))),
               add(add(mul(sub(a, c), xz), mul(d, yz)), sub(mul(e, sub(zz, xx)), mul(f, xy))),
               add(add(mul(sub(b, a), xy), mul(f, xz)), sub(mul(d, sub(xx, yy)), mul(e, yz))))
