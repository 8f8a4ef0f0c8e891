"""Obstacles in a MuJoCo model: a capsule on the world, or held on sprung slides, or on a skin.

:func:`add_obstacle` adds one :class:`~wbc.simulation.obstacle.Obstacle` to an ``MjSpec``
(:mod:`wbc.simulation.mujoco_plant` builds its model with it): a fixed one is a capsule geom
on the world body; a held one (the forearm) a body of the obstacle's mass on three slide
joints whose ``stiffness``/``damping`` are the hold spring-damper. Its surface is MuJoCo's
soft contact (:class:`~wbc.simulation.soft_contact.SoftContact`) or a spring tissue, the
capsule on a light skin body on sprung slides (:class:`~wbc.simulation.skin.SpringSkin`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbc.errors import InvalidInputError
from wbc.simulation import mjcf
from wbc.simulation.obstacle import Obstacle
from wbc.simulation.skin import SpringSkin
from wbc.simulation.soft_contact import SoftContact

#: MuJoCo mixes the ``solref``/``solimp`` of the two geoms in touch, weighted by ``solmix``;
#: the obstacle's weight dwarfs any robot geom's (1 by default), so its surface is what acts.
OBSTACLE_SOLMIX = 1e9


def add_obstacle(spec: mujoco.MjSpec, obstacle: Obstacle, index: int) -> str:
    """Add ``obstacle`` to ``spec``; returns the name of its geom.

    A :class:`~wbc.simulation.skin.SpringSkin` surface puts the geom on a skin body on three
    sprung slide joints (``<name>_skin_x/y/z``) inside the obstacle's body, whose mass is
    the obstacle's less the skin's (wbc.simulation.skin).
    """
    cap = obstacle.capsule
    centre = 0.5 * (np.asarray(cap.a, float) + np.asarray(cap.b, float))
    soft = obstacle_soft_contact(obstacle)
    skin, surface = (soft, soft.contact) if isinstance(soft, SpringSkin) else (None, soft)
    name = f"obstacle{index}_{obstacle.name}"
    r = float(cap.radius)
    body = spec.worldbody.add_body(name=name, pos=centre)
    if obstacle.mass is not None:
        mass = float(obstacle.mass) - (skin.mass if skin is not None else 0.0)
        if mass <= 0.0:
            raise InvalidInputError(f"obstacle {obstacle.name!r}: its skin outweighs it")
        body.mass = mass
        body.inertia = [0.4 * mass * r * r] * 3  # slides only: rotation never excited
        body.explicitinertial = True
        body.gravcomp = 1.0  # held: the subject carries its weight, as in the Pinocchio plant
        _add_slides(body, f"{name}_slide", obstacle.hold_stiffness, obstacle.hold_damping)
    carrier = body
    if skin is not None:
        carrier = body.add_body(name=f"{name}_skin")
        carrier.mass = skin.mass
        carrier.inertia = [0.4 * skin.mass * r * r] * 3
        carrier.explicitinertial = True
        carrier.gravcomp = 1.0
        _add_slides(carrier, f"{name}_skin", skin.stiffness, skin.damping)
    geom = f"{name}_capsule"
    carrier.add_geom(
        name=geom,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=np.concatenate([np.asarray(cap.a, float), np.asarray(cap.b, float)])
        - np.tile(centre, 2),
        size=[r, 0.0, 0.0],
        contype=mjcf.OBSTACLE_CONTYPE,
        conaffinity=mjcf.OBSTACLE_CONAFFINITY,
        condim=1,
        solref=list(surface.solref),
        solimp=list(surface.solimp),
        solmix=OBSTACLE_SOLMIX,
        mass=0.0,
    )
    return geom


def _add_slides(body: mujoco.MjsBody, prefix: str, stiffness: float, damping: float) -> None:
    """Three slide joints (world x, y, z) with the same spring and damper."""
    for axis_name, axis in zip("xyz", np.eye(3), strict=True):
        body.add_joint(
            name=f"{prefix}_{axis_name}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            stiffness=[float(stiffness), 0.0, 0.0],
            damping=[float(damping), 0.0, 0.0],
        )


def obstacle_soft_contact(obstacle: Obstacle) -> SoftContact | SpringSkin:
    """The obstacle's MuJoCo surface (``obstacle.soft``), MuJoCo's defaults if it has none."""
    soft = getattr(obstacle, "soft", None)
    return soft if soft is not None else SoftContact()
