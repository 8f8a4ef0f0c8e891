"""Where robot descriptions live: the shipped planar arm and ``example-robot-data``'s arms.

``example-robot-data`` 6 has no Python loader; its URDFs sit under
``cmeel.prefix/share/example-robot-data/robots/`` in site-packages (docs/conventions.md §5).
"""

from __future__ import annotations

import sys
import sysconfig
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from wbc.errors import RobotModelError

#: The repository's ``robots/`` folder (also shipped inside the package as ``wbc/_robots``).
_REPO_ROBOTS = Path(__file__).resolve().parent.parent / "robots"
_PKG_ROBOTS = Path(__file__).resolve().parent / "_robots"


@dataclass(frozen=True)
class RobotSpec:
    """How to build one robot: URDF, mesh folders, EE frame, joints to lock."""

    name: str
    urdf_path: Path
    package_dirs: tuple[str, ...] = ()
    ee_frame: str | None = None
    kind: str | None = None  # "planar" | "spatial"; None = guess from the joint axes
    locked_joints: tuple[str, ...] = ()


def robots_dir() -> Path:
    """The folder holding wbc's own URDFs (the repository's ``robots/``)."""
    for candidate in (_REPO_ROBOTS, _PKG_ROBOTS):
        if (candidate / "planar4" / "planar4.urdf").exists():
            return candidate
    raise FileNotFoundError(
        "wbc's robots/ folder is missing (expected robots/planar4/planar4.urdf)"
    )


def example_robot_data_dir() -> Path:
    """``…/share/example-robot-data`` inside the installed ``example-robot-data`` package."""
    roots = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *sys.path}
    for root in roots:
        share = Path(root) / "cmeel.prefix" / "share" / "example-robot-data"
        if (share / "robots").is_dir():
            return share
    raise FileNotFoundError(
        "example-robot-data is not installed (pip install example-robot-data); "
        "its URDFs are looked for under cmeel.prefix/share/example-robot-data/robots"
    )


def _erd(name: str, rel: str, ee: str, locked: tuple[str, ...] = ()) -> RobotSpec:
    share = example_robot_data_dir()
    return RobotSpec(
        name=name,
        urdf_path=share / "robots" / rel,
        package_dirs=(str(share.parent),),
        ee_frame=ee,
        kind="spatial",
        locked_joints=locked,
    )


def _catalog() -> dict[str, Callable[[], RobotSpec]]:
    return {
        "planar4": lambda: RobotSpec(
            name="planar4",
            urdf_path=robots_dir() / "planar4" / "planar4.urdf",
            ee_frame="ee",
            kind="planar",
        ),
        "panda": lambda: _erd(
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_hand_tcp",
            ("panda_finger_joint1", "panda_finger_joint2"),
        ),
        "ur5": lambda: _erd("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
        # Talos' reduced model as a fixed-base tree of 30-plus joints (scaling benchmark).
        "talos": lambda: _erd(
            "talos", "talos_data/robots/talos_full_v2.urdf", "gripper_left_base_link"
        ),
    }


#: Names accepted by :func:`wbc.load_robot`.
ROBOTS: tuple[str, ...] = ("planar4", "panda", "ur5", "talos")


def resolve_robot_spec(name_or_path: str | Path) -> RobotSpec:
    """Turn a robot name or URDF path into a :class:`RobotSpec`; ``ValueError`` if neither."""
    key = str(name_or_path)
    catalog = _catalog()
    if key in catalog:
        return catalog[key]()
    path = Path(key).expanduser()
    if path.suffix.lower() == ".urdf" or path.exists():
        if not path.is_file():
            raise RobotModelError(f"URDF file not found: {path}")
        path = path.resolve()
        # package://NAME/... resolves against a folder holding NAME/: for the usual
        # NAME/urdf/robot.urdf layout that is two levels up; try the URDF's folder and four
        # parents (the Panda by path found no meshes when only the URDF's folder was given).
        parents = (path.parent, *list(path.parents)[1:5])
        return RobotSpec(
            name=path.stem,
            urdf_path=path,
            package_dirs=tuple(dict.fromkeys(str(p) for p in parents)),
        )
    raise RobotModelError(
        f"unknown robot {key!r}: use one of {list(ROBOTS)} or a path to a URDF file"
    )
