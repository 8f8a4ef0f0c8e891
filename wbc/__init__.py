"""wbc: one variable-admittance law for cooperative motion, autonomous motion and contact reaction."""

from wbc.robot import Robot, load_robot

__all__ = ["Robot", "load_robot"]
__version__ = "0.1.0"
