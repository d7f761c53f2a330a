"""Built-in scenes: the arms of Craig's chapter 6 and the Puma 560, as functions returning Models.

``craig3``, ``planar2_steel``, ``planar3``, ``two_link`` (Craig's chapter 6),
``puma560`` (Corke's table), and ``load(name)`` for the URDF robots shipped by
example-robot-data (``available()`` lists them).
"""

from .craig import craig3, planar2_steel, planar3, two_link
from .puma560 import puma560
from .robots import available, load

__all__ = ["craig3", "planar2_steel", "planar3", "two_link", "puma560", "load", "available"]
