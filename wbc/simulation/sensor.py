"""Force sensing: what the controller is told about contacts.

The plant knows the exact force on every link; a real robot measures it through a skin, a
wrist or joint-torque sensors (the paper's Section 4.1.2). :class:`ForceSensor` turns the
true force into the reading the controller gets:

* ``"ideal"``: the true force, sampled at ``T_s``;
* ``"filtered"``: the true force plus white Gaussian noise (``noise_std`` N per axis), then a
  first-order low-pass of cut-off ``cutoff_hz``, discretised exactly at ``T_s``:
  ``y(k+1) = a y(k) + (1 − a) x(k)``, ``a = exp(−2π f_c T_s)``.

A link is reported as a :class:`wbc.Contact` while its reading exceeds ``threshold`` N (the
sensing floor; it keeps noise from being mistaken for a collision).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbc.contact import Contact
from wbc.errors import InvalidInputError
from wbc.simulation.interface import LinkForce


@dataclass(frozen=True)
class SensorConfig:
    """Sensor model settings (see the module docstring)."""

    kind: str = "ideal"
    noise_std: float = 0.0
    cutoff_hz: float = 200.0
    threshold: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in ("ideal", "filtered"):
            raise InvalidInputError(f"unknown sensor kind {self.kind!r} (ideal, filtered)")
        if self.noise_std < 0.0 or self.threshold < 0.0:
            raise InvalidInputError("noise_std and threshold must be ≥ 0")
        if not (np.isfinite(self.cutoff_hz) and self.cutoff_hz > 0.0):
            raise InvalidInputError(f"cutoff_hz must be > 0, got {self.cutoff_hz}")


class ForceSensor:
    """Per-link force readings (world frame, N) for a robot with ``n_links`` links.

    Args:
        n_links: number of links (one channel per link).
        period: sampling period ``T_s`` (s).
        config: the sensor model.
    """

    def __init__(self, n_links: int, period: float, config: SensorConfig | None = None) -> None:
        self.config = config or SensorConfig()
        self.period = period
        self._alpha = math.exp(-2.0 * math.pi * self.config.cutoff_hz * period)
        self._state = np.zeros((n_links, 3))
        self._rng = np.random.default_rng(self.config.seed)

    def read(self, true_forces: np.ndarray) -> np.ndarray:
        """One sample: ``true_forces`` (n_links × 3) → the readings (n_links × 3)."""
        x = np.asarray(true_forces, dtype=float)
        if x.shape != self._state.shape:
            raise InvalidInputError(
                f"true_forces must have shape {self._state.shape}, got {x.shape}"
            )
        if self.config.kind == "ideal":
            self._state = x.copy()
        else:
            noisy = x + self._rng.normal(0.0, self.config.noise_std, size=x.shape)
            self._state = self._alpha * self._state + (1.0 - self._alpha) * noisy
        return self._state.copy()

    def contacts(self, link_forces: Sequence[LinkForce], use_point: bool = False) -> tuple:
        """Sample the plant's link forces and return the ``wbc.Contact`` list to report.

        Args:
            link_forces: the plant's true per-link forces (links not listed carry zero).
            use_point: pass the true contact point (else the controller uses the paper's
                equivalent point).
        """
        forces = np.zeros_like(self._state)
        points: dict[int, np.ndarray] = {}
        for lf in link_forces:  # a link may carry several contact reports: their sum
            forces[lf.link - 1] += lf.force
            points[lf.link] = lf.point
        readings = self.read(forces)
        out = []
        for i, reading in enumerate(readings, start=1):
            if float(np.linalg.norm(reading)) > self.config.threshold:
                point = points.get(i) if use_point else None
                out.append(Contact(i, reading.copy(), point=point))
        return tuple(out)
