"""Joint transforms, forward kinematics, velocities and Jacobians, over any numbers.

Every joint frame {i} turns about (revolute) or slides along (prismatic) its
own z axis.  Its pose in the parent frame is the constant placement
``(R0, p0)`` times ``Rz(q_i)`` or ``Tz(q_i)`` (Craig's ``^{i-1}_i T``).

A frame *fixed to a body* is given by the body (``-1``: the base) and its
constant pose ``(R, p)`` in that body's joint frame: a link frame, a named
URDF frame, a tool.  `frame_pose` and `frame_jacobian` are the kinds
``fkine`` and ``jacobian`` (`rne.algorithms.KINDS`); their options are that
body and pose, and for the Jacobian the frame its rows are written in.
"""

from __future__ import annotations

from .._vec import IDENTITY, ZERO, Vec, add, congruence, div, mat_mat, mat_t_vec, mat_vec, mul, sub

__all__ = ["Joint", "joint_transforms", "world_frames", "world_rotation", "frame_velocities", "point_jacobian",
           "attached", "target", "jacobian_columns", "frame_pose", "frame_jacobian"]


class Joint:
    """The rotation ``R = R0 Rz(q)`` and origin ``p`` of a joint frame in its parent.

    ``cs`` is ``(cos q, sin q)`` of a revolute joint, None for a prismatic one
    (``Rz`` the identity, ``p = p0 + q z``).
    """

    __slots__ = ("R0", "cs", "p", "identity")

    def __init__(self, R0, cs, p, identity):
        self.R0, self.cs, self.p, self.identity = R0, cs, p, identity

    def to_parent(self, v):
        """``R v``: child-frame components to parent-frame components."""
        if self.cs is not None:
            c, s = self.cs
            v = Vec(sub(mul(c, v[0]), mul(s, v[1])), add(mul(s, v[0]), mul(c, v[1])), v[2])
        return v if self.identity else mat_vec(self.R0, v)

    def to_child(self, v):
        """``R^T v``: parent-frame components to child-frame components."""
        if not self.identity:
            v = mat_t_vec(self.R0, v)
        if self.cs is not None:
            c, s = self.cs
            v = Vec(add(mul(c, v[0]), mul(s, v[1])), sub(mul(c, v[1]), mul(s, v[0])), v[2])
        return v

    def congruence(self, S):
        """``R S R^T`` of a symmetric 3x3 ``S`` (child axes to parent axes)."""
        if self.cs is not None:                  # Rz S Rz^T in double angles
            c, s = self.cs
            c2, s2 = sub(mul(c, c), mul(s, s)), mul(2, mul(c, s))
            a, b, d, e, f = S[0][0], S[0][1], S[1][1], S[0][2], S[1][2]
            tr, half = add(a, d), div(sub(a, d), 2)
            xx = add(div(tr, 2), sub(mul(half, c2), mul(b, s2)))
            xy = add(mul(half, s2), mul(b, c2))
            xz, yz = sub(mul(c, e), mul(s, f)), add(mul(s, e), mul(c, f))
            S = ((xx, xy, xz), (xy, sub(tr, xx), yz), (xz, yz, S[2][2]))
        return S if self.identity else congruence(self.R0, S)


def joint_transforms(c, q, num):
    """The `Joint` of every body at joint positions ``q`` (n scalars)."""
    out = []
    for i in range(c.n):
        if c.revolute[i]:
            out.append(Joint(c.R[i], (num.cos(q[i]), num.sin(q[i])), c.p[i], c.identity[i]))
        else:
            out.append(Joint(c.R[i], None, c.p[i] + c.axis[i].scale(q[i]), c.identity[i]))
    return out


def world_frames(c, X):
    """Rotation ``^0_i R`` (row tuples) and origin ``^0 P_i`` of every joint frame.

    Parameters
    ----------
    c : rne.model.Constants
    X : list of Joint
        From `joint_transforms`.

    Returns
    -------
    list of (R, o)
    """
    out = []
    for i, J in enumerate(X):
        lam = c.parent[i]
        Rl, ol = out[lam] if lam >= 0 else (None, ZERO)
        out.append((world_rotation(Rl, J), ol + (J.p if Rl is None else mat_vec(Rl, J.p))))
    return out


def world_rotation(Rl, J):
    """``^0_i R = ^0_lambda R  R0 Rz(q)`` from the parent's rotation ``Rl`` (None: the base)."""
    A = J.R0 if Rl is None else mat_mat(Rl, J.R0)
    if J.cs is not None:                         # A Rz(q): columns 0 and 1 turn
        cq, sq = J.cs
        A = tuple((add(mul(cq, r[0]), mul(sq, r[1])), sub(mul(cq, r[1]), mul(sq, r[0])), r[2]) for r in A)
    return A


def frame_velocities(c, frames, qd):
    """Angular velocity ``w_i`` and origin velocity ``d/dt P_i`` of every joint frame, base axes."""
    w, od = [], []
    for i, (R, o) in enumerate(frames):
        lam = c.parent[i]
        wl, odl, ol = (w[lam], od[lam], frames[lam][1]) if lam >= 0 else (ZERO, ZERO, ZERO)
        z = Vec(R[0][2], R[1][2], R[2][2])
        w.append(wl + z.scale(qd[i]) if c.revolute[i] else wl)
        od.append(odl + wl.cross(o - ol) + (ZERO if c.revolute[i] else z.scale(qd[i])))
    return w, od


def point_jacobian(c, frames, body, point, rates=None):
    """Geometric Jacobian of a point fixed to ``body`` and, optionally, its rate.

    Parameters
    ----------
    c : rne.model.Constants
    frames : from `world_frames`
    body : int
    point : Vec
        The point in base coordinates.
    rates : (w, od, point_velocity), optional
        From `frame_velocities` and the point's velocity; with them the time
        derivatives of the columns are returned too.

    Returns
    -------
    cols : list of (Vec, Vec) or None
        Column ``j``: the point's velocity and the body's angular velocity per
        unit ``qd_j`` (base axes); None for joints that do not move ``body``.
    dcols : list of (Vec, Vec) or None
        Their time derivatives (None without ``rates``).
    """
    cols, dcols = [None] * c.n, [None] * c.n
    a = body
    while a >= 0:
        R, o = frames[a]
        z = Vec(R[0][2], R[1][2], R[2][2])
        r = point - o
        cols[a] = (z, ZERO) if not c.revolute[a] else (z.cross(r), z)
        if rates is not None:
            w, od, pd = rates
            wz = w[a].cross(z)                   # dz/dt: z is fixed in body a
            dcols[a] = (wz, ZERO) if not c.revolute[a] else (wz.cross(r) + z.cross(pd - od[a]), wz)
        a = c.parent[a]
    return cols, (dcols if rates is not None else None)


def attached(frames, body, pose):
    """Rotation and origin, base axes, of the frame at ``pose = (R, p)`` in joint frame {body}.

    ``body = -1`` is the base: the pose is then already in base axes.
    """
    R, p = pose
    if body < 0:
        return R, p
    Rb, ob = frames[body]
    return mat_mat(Rb, R), ob + mat_vec(Rb, p)


def target(c, body=None, pose=None):
    """The defaults of the kinematic options: the last body, its link frame (``c.frame``)."""
    body = c.n - 1 if body is None else body
    if pose is None:
        pose = c.frame[body] if body >= 0 else (IDENTITY, ZERO)
    return body, pose


def jacobian_columns(c, frames, body, pose, frame=None, rates=None):
    """Jacobian of the origin of a frame fixed to ``body``, written in ``frame``, and its rate.

    Parameters
    ----------
    c : rne.model.Constants
    frames : from `world_frames`
    body, pose
        The frame (see `attached`).
    frame : None or (int, R)
        The axes the rows are written in: None for the base axes, else the
        axes of the frame with rotation ``R`` in joint frame {body'} (``-1``:
        a constant rotation in the base).
    rates : (w, od), optional
        From `frame_velocities`: the rates of the columns are returned too.
        In a moving frame {f} they are the rates of the components,
        ``d/dt (fR^T J) = fR^T (dJ/dt - [w_f] J)`` (Craig's convention in 6.101).

    Returns
    -------
    J : list of 6 lists of n scalars
        Rows ``(v, w)``: the velocity of the point and the body's angular
        velocity per unit joint rate (zeros for joints that do not move the body).
    Jd : like ``J``, or None without ``rates``.
    """
    n = c.n
    J = [[0.0] * n for _ in range(6)]
    Jd = None if rates is None else [[0.0] * n for _ in range(6)]
    if body < 0:
        return J, Jd
    _, o = attached(frames, body, pose)
    pr = None
    if rates is not None:
        w, od = rates
        pr = (w, od, od[body] + w[body].cross(o - frames[body][1]))
    cols, dcols = point_jacobian(c, frames, body, o, pr)
    Rf = wf = None
    if frame is not None:
        fbody, R = frame
        Rf = attached(frames, fbody, (R, ZERO))[0]
        wf = ZERO if fbody < 0 or rates is None else rates[0][fbody]
    for j, col in enumerate(cols):
        if col is None:
            continue
        v, om = col
        if rates is not None:
            dv, dom = dcols[j]
            if wf is not None:
                dv, dom = dv - wf.cross(v), dom - wf.cross(om)
        if Rf is not None:
            v, om = mat_t_vec(Rf, v), mat_t_vec(Rf, om)
            if rates is not None:
                dv, dom = mat_t_vec(Rf, dv), mat_t_vec(Rf, dom)
        for a in range(3):
            J[a][j], J[3 + a][j] = v[a], om[a]
            if rates is not None:
                Jd[a][j], Jd[3 + a][j] = dv[a], dom[a]
    return J, Jd


def frame_pose(c, num, g, q, eps=None, body=None, pose=None):
    """``^0T`` of a frame fixed to a body (the kind ``fkine``): 16 scalars, row-major.

    Options: ``body`` (default the last) and ``pose`` ``(R, p)`` in its joint
    frame (default the body's link frame), see `target`.
    """
    body, pose = target(c, body, pose)
    R, p = attached(world_frames(c, joint_transforms(c, q, num)), body, pose)
    return [*R[0], p[0], *R[1], p[1], *R[2], p[2], 0.0, 0.0, 0.0, 1.0]


def frame_jacobian(c, num, g, q, eps=None, body=None, pose=None, frame=None):
    """Geometric Jacobian (the kind ``jacobian``): ``6 n`` scalars, row-major ``(6, n)``.

    Options: ``body`` and ``pose`` as in `frame_pose`; ``frame`` the axes of
    the rows (see `jacobian_columns`; default the base axes).
    """
    body, pose = target(c, body, pose)
    J, _ = jacobian_columns(c, world_frames(c, joint_transforms(c, q, num)), body, pose, frame)
    return [x for row in J for x in row]
