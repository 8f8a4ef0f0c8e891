"""A contact as reported to the controller: link, world force, optional point (Section 4.1.2).

This is the one type that sensing (a skin, a force observer, the simulated sensor) and control
share, so it sits below both: the simulation builds it without importing the controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.errors import InvalidInputError


@dataclass(frozen=True, eq=False)
class Contact:
    """One contact on the arm's body.

    Args:
        link: URDF link name or 1-based link index (link ``i`` is moved by joint ``i``).
        force: force exerted *on* the robot, world frame, 3-vector (N). Its components on the
            contact-space axes drive the contact admittance (planar arms: ``x, y``; spatial:
            ``x, y, z``).
        point: contact point, world frame (m). ``None`` uses the paper's equivalent point:
            the joint joining link ``i`` to link ``i + 1`` (for the last link, its tip).

    Raises:
        InvalidInputError: (a ``ValueError``) force or point not a finite 3-vector, or a link
            of the wrong type.
    """

    link: int | str
    force: np.ndarray
    point: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.link, bool) or not isinstance(self.link, (int, np.integer, str)):
            raise InvalidInputError(
                f"Contact.link must be a link name or 1-based index, got {self.link!r}"
            )
        force = np.array(self.force, dtype=float, copy=True).reshape(-1)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise InvalidInputError(
                f"Contact.force must be a finite 3-vector (N), got {self.force!r}"
            )
        object.__setattr__(self, "force", force)
        if self.point is not None:
            point = np.array(self.point, dtype=float, copy=True).reshape(-1)
            if point.shape != (3,) or not np.all(np.isfinite(point)):
                raise InvalidInputError(
                    f"Contact.point must be a finite 3-vector (m), got {self.point!r}"
                )
            object.__setattr__(self, "point", point)
