"""The observer as the closed loop's contact sensor: plant torques in, estimated contacts out.

In a scenario the plant is the truth and reports, every tick, the state and the joint torque
its drives applied (the mean over the tick's sub-steps: the momentum balance needs the
torque's integral over the period). :class:`ObserverSensing` plays the robot's joint torque
sensors and its controller-side estimator:

* the reported torque is measured through :class:`~wbc.estimation.sensing.TorqueNoise`;
* the wrist force/torque sensor reports the end-effector force (the cooperative hand) so
  that it is not taken for a collision;
* the model error sits on the estimator's side: it believes in link masses off by
  ``mass_error`` and compensates a joint friction the plant does not have. For the residual
  only the *difference* between the true and the modelled dynamics counts, so this is the
  same test as a plant with unknown masses and friction, without touching the plant.

Per tick: :meth:`after_tick` (``hold`` the tick's torque, ``observe`` the new state), then
:meth:`contacts` for the controller's next step — the estimate is as old as the ideal
sensor's reading (one tick).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from wbc.contact import Contact
from wbc.estimation.estimator import ContactEstimate, ContactEstimator, EstimatorConfig
from wbc.estimation.sensing import NOISE_STD, ModelMismatch, TorqueNoise
from wbc.robot import Robot
from wbc.simulation.geometry import LinkGeometry


@dataclass(frozen=True)
class SensingConfig:
    """How the observer-sensed runs are set up.

    Args:
        mass_error: the estimator's link masses and inertias are ``(1 + mass_error)`` times
            the plant's (signed).
        believed_viscous, believed_coulomb: a joint friction the estimator compensates and
            the plant does not have (N·m·s/rad, N·m).
        noise_std: white noise on the measured joint torques (N·m).
        wrist_noise_std: white noise on the wrist sensor's force (N).
        estimator: the estimator's settings; by default its thresholds tolerate the 5 %
            mass error they face.
        seed: noise seed.
    """

    mass_error: float = 0.05
    believed_viscous: float = 0.2
    believed_coulomb: float = 0.3
    noise_std: float = NOISE_STD
    wrist_noise_std: float = 0.2
    estimator: EstimatorConfig = field(default_factory=lambda: EstimatorConfig(mass_error=0.05))
    seed: int = 0

    def describe(self) -> dict[str, float]:
        """JSON-friendly summary for a log's ``meta``."""
        return {
            "mass_error": self.mass_error,
            "believed_viscous": self.believed_viscous,
            "believed_coulomb": self.believed_coulomb,
            "noise_std": self.noise_std,
            "wrist_noise_std": self.wrist_noise_std,
            "threshold_mass_error": self.estimator.mass_error,
            "observer_gain": float(np.max(self.estimator.gain)),
            "seed": self.seed,
        }


def believed_robot(robot: Robot, mass_error: float) -> Robot:
    """A copy of ``robot`` whose model's link inertias are scaled by ``1 + mass_error``."""
    model = ModelMismatch(1.0 + mass_error).true_model(robot.model)
    return replace(robot, model=model, data=model.createData())


class ObserverSensing:
    """Contact sensing by the momentum observer inside a scenario loop.

    Args:
        robot: the arm as the plant simulates it.
        config: the sensing set-up.
        geometry: the link capsules the estimator identifies on (the plant's, when they are
            not the default joint-to-joint ones).
    """

    def __init__(
        self,
        robot: Robot,
        config: SensingConfig | None = None,
        geometry: LinkGeometry | None = None,
    ) -> None:
        self.config = cfg = config or SensingConfig()
        est_cfg = replace(cfg.estimator, viscous=cfg.believed_viscous, coulomb=cfg.believed_coulomb)
        self.estimator = ContactEstimator(believed_robot(robot, cfg.mass_error), est_cfg, geometry)
        self.noise = TorqueNoise(std=cfg.noise_std, seed=cfg.seed)
        self._wrist = np.random.default_rng(cfg.seed + 1)
        self.estimate: ContactEstimate | None = None

    def start(self, q: np.ndarray, qdot: np.ndarray) -> None:
        """First sample, before the first tick."""
        self.estimator.reset()
        self.estimate = self.estimator.observe(q, qdot)

    def after_tick(
        self, tau_mean: np.ndarray, ee_force: np.ndarray | None, q: np.ndarray, qdot: np.ndarray
    ) -> ContactEstimate:
        """The tick's mean drive torque and EE force, then the state at its end."""
        if self.estimate is None:
            self.start(q, qdot)  # a loop that forgot start(): begin at the current state
            return self.estimate  # type: ignore[return-value]
        wrist = None
        if ee_force is not None:
            wrist = np.asarray(ee_force, dtype=float) + (
                self.config.wrist_noise_std * self._wrist.standard_normal(3)
            )
        self.estimator.hold(self.noise.measure(tau_mean), wrist)
        self.estimate = self.estimator.observe(q, qdot)
        return self.estimate

    def contacts(self) -> list[Contact]:
        """The latest estimate as ``UnifiedController.step(contacts=…)`` wants it."""
        return [] if self.estimate is None else self.estimate.contacts

    def log_fields(self) -> dict[str, object]:
        """``estimated_force`` (3, world, N), ``estimated_link`` (−1: none), ``detected``,
        ``estimated_point`` (3, NaN when none) and the residual, for one log row."""
        est = self.estimate
        ident = None if est is None else est.identification
        return {
            "estimated_force": np.zeros(3) if ident is None else ident.force,
            "estimated_link": -1 if ident is None else int(ident.link),
            "detected": bool(est is not None and est.detected),
            "estimated_point": np.full(3, np.nan) if ident is None else ident.point,
            "residual": np.zeros(self.estimator.robot.nv) if est is None else est.residual,
        }
