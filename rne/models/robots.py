"""The robots shipped by example-robot-data, loaded from the installed package.

Needs the ``robots`` extra (``pip install rne[robots]``: Pinocchio parses the
URDFs).  Nothing is downloaded: the URDF files are found in the installed
package (``<site-packages>/cmeel.prefix/share/example-robot-data/robots``).
Every robot gets a fixed base, also those meant to float (humanoids,
quadrupeds): their root link is the base frame.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["load", "available", "urdf_path", "data_dir", "robot_name"]

_EXTRA = "pip install rne[robots]"
_SHARE = Path("share", "example-robot-data", "robots")

# name -> URDF path under the robots directory (names as example-robot-data's loaders)
ROBOTS = {
    "a1": "a1_description/urdf/a1.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "anymal_kinova": "anymal_b_simple_description/robots/anymal-kinova.urdf",
    "asr_twodof": "asr_twodof_description/urdf/TwoDofs.urdf",
    "b1": "b1_description/urdf/b1.urdf",
    "b1_z1": "b1_description/urdf/b1-z1.urdf",
    "baxter": "baxter_description/urdf/baxter.urdf",
    "bolt": "bolt_description/robots/bolt.urdf",
    "borinot": "borinot_description/urdf/borinot_flying_arm_2.urdf",
    "centauro": "centauro_description/urdf/centauro.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous": "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_simple": "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "finger_edu": "finger_edu_description/robots/finger_edu.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_with_hand": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "hextilt": "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
    "human": "human_description/robots/human.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "icub_reduced": "icub_description/robots/icub_reduced.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "laikago": "laikago_description/urdf/laikago.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "pr2": "pr2_description/urdf/pr2.urdf",
    "quadruped": "quadruped_description/urdf/quadruped.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "romeo_small": "romeo_description/urdf/romeo_small.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "simple_humanoid_classical": "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
    "solo8": "solo_description/robots/solo.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "talos_arm": "talos_data/robots/talos_left_arm.urdf",
    "talos_full": "talos_data/robots/talos_full_v2.urdf",
    "tiago": "tiago_description/robots/tiago.urdf",
    "tiago_dual": "tiago_description/robots/tiago_dual.urdf",
    "tiago_no_hand": "tiago_description/robots/tiago_no_hand.urdf",
    "tiago_pro": "tiago_pro_description/robots/tiago_pro.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur3_gripper": "ur_description/urdf/ur3_gripper.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur5_gripper": "ur_description/urdf/ur5_gripper.urdf",
    "ur5_limited": "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
}


def _candidates() -> Iterator[Path]:
    try:  # the wheel's own record of where it put its files
        yield Path(importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix")) / _SHARE
    except importlib.metadata.PackageNotFoundError:
        pass
    for entry in sys.path:  # cmeel wheels in any site-packages; conda / ROS prefixes
        p = Path(entry or ".")
        yield p / "cmeel.prefix" / _SHARE
        yield p.parents[2] / _SHARE if len(p.parents) > 2 else p / _SHARE
    for prefix in (sys.prefix, os.environ.get("CONDA_PREFIX"),
                   *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if prefix:
            yield Path(prefix) / _SHARE


def data_dir() -> Path:
    """The ``robots`` directory of the installed example-robot-data.

    Raises
    ------
    ModuleNotFoundError
        If example-robot-data is not installed.
    """
    for path in _candidates():
        if path.is_dir():
            return path
    raise ModuleNotFoundError(
        f"example-robot-data is not installed (needed for rne.models.load): {_EXTRA}"
    )


def robot_name(name: str) -> str:
    """The robot named ``name``, in any case: ``"Panda"`` and ``"UR5"`` name ``"panda"`` and ``"ur5"``.

    Parameters
    ----------
    name : str
        A robot name (see `available`), in any case.

    Returns
    -------
    str
        The name as `ROBOTS` spells it.

    Raises
    ------
    TypeError
        ``name`` is not a str.
    ValueError
        No robot has that name; the message suggests the closest names.
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, got {type(name).__name__}")
    if name in ROBOTS:
        return name
    folded = {key.lower(): key for key in ROBOTS}
    if name.lower() in folded:
        return folded[name.lower()]
    close = difflib.get_close_matches(name.lower(), list(folded), n=3)
    hint = f"did you mean {' or '.join(repr(folded[c]) for c in close)}? " if close else ""
    raise ValueError(f"unknown robot {name!r}; {hint}available: {sorted(ROBOTS)}")


def urdf_path(name: str) -> Path:
    """Path of the URDF file of robot ``name`` (see `available`; any case, see `robot_name`)."""
    name = robot_name(name)
    path = data_dir() / ROBOTS[name]
    if not path.is_file():
        raise FileNotFoundError(f"robot {name!r}: {path} is missing in this example-robot-data version")
    return path


def available() -> list:
    """Names of the robots `load` can build from the installed example-robot-data.

    Returns
    -------
    list of str
        Sorted; empty when example-robot-data is not installed.
    """
    try:
        root = data_dir()
    except ModuleNotFoundError:
        return []
    return sorted(k for k, v in ROBOTS.items() if (root / v).is_file())


def load(name: str, **kwargs: Any) -> Model:
    """A fixed-base model of an example-robot-data robot.

    Parameters
    ----------
    name : str
        One of `available()`, in any case (``"Panda"`` is ``"panda"``):
        ``"ur5"``, ``"panda"`` (7 arm joints and 2 fingers), ``"kinova"``,
        ``"baxter"`` (two arms and the head, 19 joints),
        ``"talos"`` (humanoid tree, 32 joints), ``"talos_full"`` (44),
        ``"talos_arm"`` (7), ``"tiago"``, ``"pr2"``, ``"double_pendulum"``...
    **kwargs
        Passed to `rne.Model.from_urdf` (``gravity``, ``check_inertia``, ``warn``).

    Returns
    -------
    Model
        Named ``name`` (as `available` spells it) unless ``name=`` is given.

    Raises
    ------
    ValueError
        ``name`` is no robot's; the message suggests the closest names.
    ModuleNotFoundError
        If Pinocchio or example-robot-data is missing (``pip install rne[robots]``).
    """
    from ..urdf import from_urdf

    name = robot_name(name)
    kwargs.setdefault("name", name)
    return from_urdf(urdf_path(name), **kwargs)
