"""The collision experiment on the Panda, for ideal against observer sensing.

The paper's experiment is planar; this is its spatial counterpart for the arm users own.
The Panda starts in its "ready" pose with the EE task ``ṗ_o`` = 1 m/s straight down (no
rotation, ``m = 6``); the same held forearm as the planar run (2 kg behind a weak spring,
Hunt–Crossley surface, :func:`wbc.scenarios.collision.forearm_obstacle`) is placed, from an
obstacle-free rehearsal, one link-plus-forearm radius ahead of the middle of link 4 (the
elbow) along its velocity, across the link. Runs: no reaction and the two contact
admittances of the planar experiment, each with the ideal force sensor and with the
momentum observer (:mod:`wbc.estimation.sensed`), compared by
:func:`wbc.estimation.comparison.compare_sensing`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.estimation.comparison import compare_sensing
from wbc.estimation.sensed import ObserverSensing, SensingConfig
from wbc.robot import Robot
from wbc.scenarios import collision
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import Capsule, LinkGeometry, make_plant

START_Q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
TASK_VELOCITY = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
CONTACT_LINK = 4
#: Run length after the planned impact (s).
AFTER_IMPACT = 0.5


def _inputs(t, plant) -> dict:
    return {"mode": "cooperative", "task_velocity": TASK_VELOCITY}


def _initial_velocity(robot: Robot, method: str) -> np.ndarray:
    return collision._controller(robot, method, False).step(
        START_Q, np.zeros(robot.nv), task_velocity=TASK_VELOCITY).qdot


def _link_point(robot: Robot, geometry: LinkGeometry, q: np.ndarray, qdot: np.ndarray):
    """Middle of link 4's capsule axis, its velocity and the axis direction."""
    robot.update(q)
    a, b = geometry.segments(robot.data)[CONTACT_LINK - 1]
    point = 0.5 * (a + b)
    velocity = robot.point_jacobian(CONTACT_LINK, point)[:3] @ qdot
    return point, velocity, (b - a) / np.linalg.norm(b - a)


def place_forearm(robot: Robot, method: str = "kkt", plant: str = "pinocchio",
                  horizon: float = 0.3, lead: float = 0.05) -> collision.CollisionSetup:
    """Rehearse without the forearm; place it ahead of link 4's middle ``lead`` s in."""
    sim = make_plant(plant, robot, START_Q, _initial_velocity(robot, method))
    controller = collision._controller(robot, method, False)
    geometry = LinkGeometry(robot)
    for k in range(int(round(horizon / DEFAULT_PERIOD))):
        if k * DEFAULT_PERIOD >= lead:
            point, velocity, axis = _link_point(robot, geometry, sim.q, sim.qdot)
            speed = float(np.linalg.norm(velocity))
            direction = velocity / speed
            across = np.cross(axis, direction)
            across /= np.linalg.norm(across)
            centre = point + (geometry.radii[CONTACT_LINK - 1] + collision.FOREARM_RADIUS) * (
                direction)
            forearm = Capsule(centre - 0.15 * across, centre + 0.15 * across,
                              collision.FOREARM_RADIUS)
            return collision.CollisionSetup(forearm, k * DEFAULT_PERIOD, speed)
        cmd = controller.step(sim.q, sim.qdot, task_velocity=TASK_VELOCITY)
        sim.advance(cmd.qdot, DEFAULT_PERIOD)
    raise ValueError("link 4 never started moving")  # pragma: no cover


def simulate_run(robot, setup, name, react, contact_mass=1.0, contact_damping=100.0,
                 method="kkt", after_impact=AFTER_IMPACT, plant="pinocchio", sensing=None,
                 progress=None):
    """One Panda collision run (``sensing``: ``None`` ideal, else the observer set-up)."""
    obstacle = collision.forearm_obstacle(setup)
    sim = make_plant(plant, robot, START_Q, _initial_velocity(robot, method),
                     obstacles=[obstacle])
    controller = collision._controller(robot, method, react, contact_mass, contact_damping)
    meta = {"robot": robot.name, "scenario": "collision", "run": name, "method": method,
            "react_to_contacts": react, "contact_mass": contact_mass,
            "contact_damping": contact_damping, "task_velocity": TASK_VELOCITY.tolist(),
            "contact_link": CONTACT_LINK, "impact_time_planned": setup.impact_time,
            "impact_speed_planned": setup.impact_speed, "obstacles": [obstacle.to_dict()],
            "plant": plant, "sensing": "ideal" if sensing is None else "observer"}
    observer = None
    if sensing is not None:
        meta["observer"] = sensing.describe()
        observer = ObserverSensing(robot, sensing)
    loop = LoopConfig(duration=setup.impact_time + after_impact)
    return run_loop(robot, controller, sim, loop, _inputs, meta, progress, sensing=observer)


def reproduce(out_dir: Path, method: str = "kkt", quick: bool = False, progress: bool = True,
              plant: str = "pinocchio", sensing: str = "observer") -> ScenarioResult:
    """Ideal and observer runs on the Panda, their logs, the comparison table and summary."""
    robot = wbc.load_robot("panda")
    setup = place_forearm(robot, method, plant)
    runs = [("no_reaction", False, 1.0, 100.0)] + [
        (f"reaction_{i}", True, m, c) for i, (m, c) in enumerate(collision.REACTION_SETS, 1)]
    after = 0.3 if quick else AFTER_IMPACT
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(runs) * 2
    comparison, files, table = {}, [], []
    with progress_bar(ticks, "collision (panda)", progress) as advance:
        for name, react, m_c, c_c in runs:
            ideal = simulate_run(robot, setup, name, react, m_c, c_c, method, after, plant,
                                 None, advance)
            files.append(ideal.save(out_dir / f"panda_{name}.npz"))
            observed = simulate_run(robot, setup, name, react, m_c, c_c, method, after, plant,
                                    SensingConfig(), advance)
            files.append(observed.save(out_dir / f"panda_{name}_observer.npz"))
            comparison[name] = c = compare_sensing(ideal.arrays(), observed.arrays())
            table += [
                TableRow(f"panda, {name}: peak force, ideal → observer (N)", "—",
                         f"{c['ideal_peak_force']:.1f} → {c['observer_peak_force']:.1f} "
                         f"({100 * (c['peak_ratio'] - 1):+.0f} %)"),
                TableRow(f"panda, {name}: detection delay (ms) / false detections", "— / 0",
                         f"{_ms(c['detection_delay'])} / {c['false_detections']}"),
                TableRow(f"panda, {name}: right link / point error / force error (median)",
                         "—", f"{100 * c.get('right_link_share', math.nan):.0f} % / "
                              f"{1e3 * c.get('point_error_median', math.nan):.1f} mm / "
                              f"{c.get('force_error_median', math.nan):.1f} N"),
                TableRow(f"panda, {name}: re-strikes ideal / observer", "—",
                         f"{c['ideal_restrikes']} / {c['observer_restrikes']}"),
            ]
    summary = {"robot": "panda", "method": method, "plant": plant, "sensing": sensing,
               "impact_speed_planned": setup.impact_speed, "contact_link": CONTACT_LINK,
               "observer": comparison | {"config": SensingConfig().describe()}}
    files.append(write_summary(out_dir / "summary_panda.json", summary))
    return ScenarioResult("collision", summary, tuple(table), tuple(files))


def _ms(seconds: float) -> str:
    return "—" if not math.isfinite(seconds) else f"{1e3 * seconds:.1f}"
