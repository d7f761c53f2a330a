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

import importlib as _importlib

_MISSING = []
for _name in ("viser", "trimesh"):
    try:
        _importlib.import_module(_name)
    except ImportError:
        _MISSING.append(_name)
if _MISSING:
    raise ImportError(f"rne.view needs the view extra ({' and '.join(_MISSING)} missing): pip install \"rne[view]\"")

from . import shapes  # noqa: F401, E402  (rne.view.shapes: what the viewer draws, its own API page)
from .viewer import Viewer, play, show  # noqa: E402

__all__ = ["show", "play", "Viewer"]
