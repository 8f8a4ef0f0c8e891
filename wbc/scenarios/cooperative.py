"""Cooperative motion with a stiff human (Section 2, docs/cooperative.md): energy and human effort.

A simulated hand pulls the EE along a minimum-jerk path (:data:`HAND_DISPLACEMENT` in
:data:`HAND_DURATION`) through a spring of stiffness ``k_h`` (the human arm):
``F = k_h (h(t) − p)``. The force is measured (ideal sensor) and fed to the controller in
cooperative mode. Three controllers, for increasing ``k_h``:

* ``fixed_low``: a fixed low damping (:data:`LOW_DAMPING`), no stability switch;
* ``fixed_high``: a fixed high damping (:data:`HIGH_DAMPING`), no stability switch;
* ``scheme``: the paper's Eq. 6 (intention damping ``C_vi``, switched to ``C_s`` when it
  falls under the stability frontier ``C_c`` for the estimated ``k_h``), told the loop it
  runs in (one tick of command delay, the servo's lag ``1/K_v``).

The loop has what makes admittance control go unstable on a stiff environment: a light
virtual mass (:data:`VIRTUAL_MASS`), a stiff velocity servo (:data:`SERVO_GAIN`) and a
one-tick command delay. Energy is the arm's kinetic energy plus the hand spring's
potential; the human's effort is the work ``∫ F · ḣ dt`` their hand does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

import wbc
from wbc.controller.config import DEFAULT_PERIOD, CooperativeConfig
from wbc.scenarios import plots
from wbc.scenarios.provenance import scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import PlantConfig, RunLog, make_plant

START_Q = np.array([0.3, 0.9, 0.6, 0.3])
HAND_DISPLACEMENT = np.array([0.3, -0.1, 0.0])
HAND_DURATION = 1.5
DURATION = 2.5
VIRTUAL_MASS = 1.0
SERVO_GAIN = 3000.0
COMMAND_DELAY = 1
LOW_DAMPING = 5.0
HIGH_DAMPING = 300.0
HUMAN_STIFFNESSES = (1000.0, 5000.0, 10000.0, 20000.0)
QUICK_STIFFNESSES = (1000.0, 20000.0)
CONTROLLERS = ("fixed_low", "fixed_high", "scheme")


class Hand:
    """``h(t)``: minimum-jerk from ``start`` by ``displacement`` in ``duration``; spring ``k_h``."""

    def __init__(
        self, start: np.ndarray, displacement: np.ndarray, duration: float, stiffness: float
    ) -> None:
        self.start, self.displacement = start, displacement
        self.duration, self.stiffness = duration, stiffness

    def path(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / self.duration if tau < 1 else 0.0
        return self.start + s * self.displacement, ds * self.displacement

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.stiffness * (self.path(t)[0] - p)


def cooperative_config(kind: str) -> CooperativeConfig:
    if kind == "fixed_low":
        c = LOW_DAMPING
    elif kind == "fixed_high":
        c = HIGH_DAMPING
    elif kind == "scheme":
        return CooperativeConfig(robot_lag=1.0 / SERVO_GAIN, delay_samples=COMMAND_DELAY)
    else:
        raise ValueError(f"unknown cooperative controller {kind!r}; choose from {CONTROLLERS}")
    return CooperativeConfig(
        nominal_damping=c, min_damping=c, max_damping=c, intention_gain=0.0, stability=False
    )


def simulate(
    robot: wbc.Robot,
    kind: str,
    human_stiffness: float,
    duration: float = DURATION,
    method: str = "kkt",
    progress=None,
    plant_kind: str = "pinocchio",
) -> tuple[RunLog, Hand]:
    hand = Hand(robot.ee_position(START_Q), HAND_DISPLACEMENT, HAND_DURATION, human_stiffness)
    plant = make_plant(
        plant_kind, robot, START_Q, config=PlantConfig(servo_gain=SERVO_GAIN), ee_force=hand
    )
    ctrl = wbc.UnifiedController(
        robot,
        scenario_config(method=method, mass=VIRTUAL_MASS, cooperative=cooperative_config(kind)),
    )
    meta = {
        "robot": robot.name,
        "scenario": "cooperative",
        "run": f"{kind}_kh{human_stiffness:g}",
        "method": method,
        "human_stiffness": human_stiffness,
        "controller": kind,
        "virtual_mass": VIRTUAL_MASS,
        "servo_gain": SERVO_GAIN,
        "obstacles": [],
        "plant": plant_kind,
        "hand": {
            "start": hand.start.tolist(),
            "displacement": HAND_DISPLACEMENT.tolist(),
            "duration": HAND_DURATION,
        },
    }
    loop = LoopConfig(duration=duration, command_delay=COMMAND_DELAY)
    log = run_loop(robot, ctrl, plant, loop, lambda t, p: {"mode": "cooperative"}, meta, progress)
    return log, hand


def energy_and_effort(robot: wbc.Robot, arrays: dict[str, np.ndarray], hand: Hand) -> dict:
    """Energy series and its growth, the hand's work, the peak force."""
    t = arrays["t"]
    data = robot.model.createData()
    kinetic = np.array(
        [
            pin.computeKineticEnergy(robot.model, data, q, v)
            for q, v in zip(arrays["q"], arrays["qdot"], strict=True)
        ]
    )
    hand_pos = np.array([hand.path(ti)[0] for ti in t])
    hand_vel = np.array([hand.path(ti)[1] for ti in t])
    spring = 0.5 * hand.stiffness * np.sum((hand_pos - arrays["ee_pos"]) ** 2, axis=1)
    energy = kinetic + spring
    force = arrays["ee_force"]
    # The hand's own motion stores at most ½ m_arm v² + spring energy; an unstable loop
    # pumps far more in, then sustains a limit cycle (velocity and torque limits) after the
    # hand has stopped, where a stable one decays to rest.
    final = t >= t[-1] - 0.3
    return {
        "energy": energy,
        "energy_peak": float(energy.max()),
        "energy_final": float(energy[final].mean()),
        "human_work": float(np.sum(np.sum(force * hand_vel, axis=1)) * (t[1] - t[0])),
        "peak_force": float(np.linalg.norm(force, axis=1).max()),
        "stability_switch_ticks": int(np.sum(arrays["delta"] < 1.0)),
    }


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Every controller at every human stiffness: logs, energy/effort plot, summary."""
    if robot_name != "planar4":
        raise ValueError("the cooperative scenario runs on planar4")
    robot = wbc.load_robot(robot_name)
    stiffnesses = QUICK_STIFFNESSES if quick else HUMAN_STIFFNESSES
    results: dict[str, dict[float, dict]] = {kind: {} for kind in CONTROLLERS}
    files = []
    ticks = int(DURATION / DEFAULT_PERIOD) * len(stiffnesses) * len(CONTROLLERS)
    with progress_bar(ticks, "cooperative", progress) as advance:
        for k_h in stiffnesses:
            for kind in CONTROLLERS:
                log, hand = simulate(
                    robot, kind, k_h, method=method, progress=advance, plant_kind=plant
                )
                files.append(log.save(out_dir / f"{kind}_kh{k_h:g}.npz"))
                arrays = log.arrays()
                results[kind][k_h] = energy_and_effort(robot, arrays, hand) | {"t": arrays["t"]}
    files.append(
        plots.cooperative_figure(results, stiffnesses, HAND_DURATION, out_dir / "cooperative.png")
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "virtual_mass": VIRTUAL_MASS,
        "low_damping": LOW_DAMPING,
        "high_damping": HIGH_DAMPING,
        "runs": {
            kind: {
                f"{k:g}": {n: v for n, v in r.items() if n not in ("energy", "t")}
                for k, r in per.items()
            }
            for kind, per in results.items()
        },
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    stiff = stiffnesses[-1]
    low, high, scheme = (results[k][stiff] for k in CONTROLLERS)

    def energy(r: dict) -> str:
        return f"peak {r['energy_peak']:.3g} J, last 0.3 s {r['energy_final']:.2g} J"

    table = (
        TableRow(f"k_h={stiff:g}: energy, fixed low damping", "grows (unstable)", energy(low)),
        TableRow(f"k_h={stiff:g}: energy, fixed high damping", "bounded", energy(high)),
        TableRow(f"k_h={stiff:g}: energy, scheme", "bounded", energy(scheme)),
        TableRow(
            f"k_h={stiff:g}: human work (J), high damping vs scheme",
            "scheme ≪ high",
            f"{high['human_work']:.1f} vs {scheme['human_work']:.1f}",
        ),
    )
    return ScenarioResult("cooperative", summary, table, tuple(files))
