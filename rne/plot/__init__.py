"""Ready-made figures (needs matplotlib: ``pip install 'rne[plot]'``).

Every axis carries the quantity's name and unit; revolute joints are shown in
degrees, prismatic ones in metres.

* `joints`, `trajectory`, `energy`, `cartesian`: quantities against time;
* `arm`, `snapshots`: stick figures projected on a base-frame plane;
* `robot`: a model in 3D (its kinematic tree, joint axes, frames, tool);
* `animate`: a trajectory as an animation, 3D or in the plane of a planar
  arm, saved fast to GIF or MP4.

matplotlib is imported on the first figure, not with the package.
"""

from .figures import arm, cartesian, energy, joints, snapshots, trajectory
from .movie import animate
from .views import robot

__all__ = ["joints", "trajectory", "energy", "cartesian", "arm", "snapshots", "robot", "animate"]
