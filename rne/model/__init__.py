"""Links and the one model form every algorithm works on.

A `Model` is a kinematic tree of ``n`` bodies, each joined to its parent by one
revolute or prismatic joint.  Whatever the source (modified DH, standard DH,
URDF), it is converted once, at construction, into this form:

* body ``i`` carries a *joint frame* {i} that turns about (revolute) or slides
  along (prismatic) its own z axis, as in Craig;
* ``placement`` is the constant pose of {i} in its parent's joint frame at
  ``q_i = 0``; the joint then applies ``Rz(q_i)`` or ``Tz(q_i)``;
* mass, centre of mass and rotational inertia are stored in the joint frame;
* ``frame`` is the constant pose, in {i}, of the frame the user named the link
  by (the standard-DH link frame, the URDF link frame); `fkine` and `jacobian`
  report that frame.

No algorithm ever branches on the convention the model came from.

Numbering, the same in every function of `rne`:

* a *joint* is its 0-based index ``0..n-1`` (as in ``q[j]``) or its name
  (``model.joint_names``): ``Model.reduced(lock=...)``, `Model.joint_index`,
  ``rne simulate --lock``;
* a *link frame* is Craig's frame number ``0..n`` -- 0 is the base frame {0},
  ``i`` the frame of link ``i`` -- or a link name, or the name of one of
  ``model.frames``: ``fkine``/``jacobian``/``cartesian_dynamics``/
  ``link_kinematics(link=...)``, ``jacobian(frame=...)``, ``reduced(tip=...)``,
  `Model.link_index`;
* link ``i`` is *body* ``i - 1``, moved by joint ``i - 1``: frame 3 is carried
  by joint 2 (``q[2]``), and per-body arrays (``model.mass[2]``) belong to it.

Where things live: `Link` and the conversion of DH rows into joint frames in
`rne.model.links`; `Model` in `rne.model.record`, its constructor's checks in
`rne.model.validation`; `Constants`, the numbers the algorithms read, in
`rne.model.constants`; the content digest and pickling by content in
`rne.model.identity`.
"""

from .constants import Constants
from .identity import _restore  # noqa: F401  (pickles of models written before the split name rne.model._restore)
from .links import Link, dh_frames
from .record import Model

__all__ = ["Link", "Model", "Constants", "dh_frames"]
