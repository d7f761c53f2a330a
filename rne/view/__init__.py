"""A browser viewer: models and trajectories in 3D, with their meshes (needs ``pip install "rne[view]"``).

`show` draws a model at a configuration, with a slider per joint; `play` plays
an `rne.Trajectory` with a time slider and a play box.  Both return a `Viewer`
serving the page from this machine (viser: the page and its scripts come with
the package, nothing is fetched from the internet); open ``viewer.url`` in a
browser, or let Jupyter display the viewer as an iframe.  Robots loaded from
example-robot-data (`rne.models.load`) are drawn with their URDF meshes; other
models, such as the DH arms of `rne.models`, with cylinders and boxes built
from their kinematic tables (`rne.view.shapes`).  Every link frame is placed by
`rne.fkine`.

``import rne`` does not import this package (nor viser): ``import rne.view``.
"""

try:
    import trimesh  # noqa: F401
    import viser  # noqa: F401
except ImportError as exc:
    raise ImportError(f'rne.view needs the view extra ({exc.name} is missing): pip install "rne[view]"') from exc

from . import shapes  # noqa: F401  (rne.view.shapes: what the viewer draws, its own API page)
from .viewer import Viewer, play, show

__all__ = ["show", "play", "Viewer"]
