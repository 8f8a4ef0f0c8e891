"""Cooperative motion with a stiff human (Section 2, docs/cooperative.md): where Eq. 6 matters.

A simulated hand pulls the EE along a minimum-jerk path (:data:`HAND_DISPLACEMENT` in
:data:`HAND_DURATION`) through a spring of stiffness ``k_h`` (the human arm):
``F = k_h (h(t) − p)``. The force is measured (ideal sensor) and fed to the controller in
cooperative mode. Five controllers, over a grid of human stiffness ``k_h`` and command delay:

* ``fixed_low`` / ``fixed_high``: a fixed low / high damping (:data:`LOW_DAMPING`,
  :data:`HIGH_DAMPING`), no stability switch;
* ``fixed_nominal``: the fixed nominal damping ``c_0`` of the intention law
  (:data:`NOMINAL_DAMPING`), no switch: is ``c_0`` stable on its own?
* ``no_switch``: the intention damping ``C_vi`` without Eq. 6 (``stability=False``): the
  scheme minus the switch;
* ``switch_only``: Eq. 6 (``C_vi``, switched to ``C_s`` when it falls under the stability
  frontier ``C_c`` for the estimated ``k_h``), told the loop it runs in (the delay, the
  servo's lag ``1/K_v``), on the RLS estimate alone: without the energy tank and without
  the held contact stiffness;
* ``scheme``: the controller's default, Eq. 6 on the higher of the estimate and the
  stiffness each axis has shown in contact (docs/cooperative.md §3), and the energy tank
  (the passivity monitor: while it is empty, an axis that keeps creating energy gets the
  stable damping of a stiffer environment, raised tick by tick until the creation stops;
  docs/cooperative.md §7).

The loop has what makes admittance control go unstable on a stiff environment: a light
virtual mass (:data:`VIRTUAL_MASS`), a stiff velocity servo (:data:`SERVO_GAIN`) and a
command delay of 1 or 2 ticks. ``C_c`` at the true ``k_h`` grows with both
(``≈ k_h (1/K_v + d T_s)``): the switch can only matter where ``C_c`` exceeds what the
baselines apply. Energy is the arm's kinetic energy plus the hand spring's potential; the
human's effort is the work ``∫ F · ḣ dt`` their hand does.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.errors import UnsupportedRobotError
from wbc.scenarios import plots
from wbc.scenarios.cooperative_report import (
    energy_and_effort,
    stable,
    switch_matters,
    table,
    true_frontier,
)
from wbc.scenarios.cooperative_setup import (
    COMMAND_DELAY,
    CONTROLLERS,
    DELAYS,
    DURATION,
    HAND_DISPLACEMENT,
    HAND_DURATION,
    HIGH_DAMPING,
    HUMAN_STIFFNESSES,
    LOW_DAMPING,
    NOMINAL_DAMPING,
    QUICK_STIFFNESSES,
    SERVO_GAIN,
    START_Q,
    UNSTABLE_ENERGY,
    VIRTUAL_MASS,
    Hand,
    cooperative_config,
)
from wbc.scenarios.provenance import collects_runs, scenario_config
from wbc.scenarios.result import ScenarioResult, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import PlantConfig, RunLog, make_plant

__all__ = [
    "COMMAND_DELAY",
    "CONTROLLERS",
    "DELAYS",
    "DURATION",
    "HAND_DISPLACEMENT",
    "HAND_DURATION",
    "HIGH_DAMPING",
    "HUMAN_STIFFNESSES",
    "Hand",
    "LOW_DAMPING",
    "NOMINAL_DAMPING",
    "QUICK_STIFFNESSES",
    "SERVO_GAIN",
    "START_Q",
    "UNSTABLE_ENERGY",
    "VIRTUAL_MASS",
    "cooperative_config",
    "energy_and_effort",
    "reproduce",
    "run_name",
    "simulate",
    "stable",
    "switch_matters",
    "table",
    "true_frontier",
]


def simulate(
    robot: wbc.Robot,
    kind: str,
    human_stiffness: float,
    duration: float = DURATION,
    method: str = "kkt",
    progress=None,
    plant_kind: str = "pinocchio",
    delay: int = COMMAND_DELAY,
    human_stiffness_floor: float | None = None,
    cooperative_overrides: dict[str, Any] | None = None,
) -> tuple[RunLog, Hand]:
    """One controller guided by the hand for :data:`DURATION`; returns its log and the hand.

    ``human_stiffness_floor``: a lower bound on ``k_h`` the controller is told (its estimate's
    clamp floor and start, ``CooperativeConfig.human_stiffness_min``/``_initial``). Without it
    the frontier assumes what the force increments show, which a hand moving with the EE
    does not (docs/cooperative.md §3); with the true ``k_h`` as the floor the damping never
    drops below the frontier at the true ``k_h``.

    ``cooperative_overrides``: fields of the controller's ``CooperativeConfig`` to replace,
    e.g. ``{"stiffness_confidence": 3.0, "stiffness_bound_max": 1e5}`` for the belief that
    does not fall without evidence (docs/cooperative.md §3).
    """
    config = cooperative_config(kind, delay)
    if human_stiffness_floor is not None:
        config = replace(
            config,
            human_stiffness_min=human_stiffness_floor,
            human_stiffness_initial=max(config.human_stiffness_initial, human_stiffness_floor),
        )
    if cooperative_overrides:
        config = replace(config, **cooperative_overrides)
    hand = Hand(robot.ee_position(START_Q), HAND_DISPLACEMENT, HAND_DURATION, human_stiffness)
    plant = make_plant(
        plant_kind, robot, START_Q, config=PlantConfig(servo_gain=SERVO_GAIN), ee_force=hand
    )
    ctrl = wbc.UnifiedController(
        robot,
        scenario_config(method=method, mass=VIRTUAL_MASS, cooperative=config),
    )
    meta = {
        "robot": robot.name,
        "scenario": "cooperative",
        "run": run_name(kind, human_stiffness, delay),
        "method": method,
        "human_stiffness": human_stiffness,
        "controller": kind,
        "virtual_mass": VIRTUAL_MASS,
        "servo_gain": SERVO_GAIN,
        "command_delay": delay,
        "obstacles": [],
        "plant": plant_kind,
        "hand": {
            "start": hand.start.tolist(),
            "displacement": HAND_DISPLACEMENT.tolist(),
            "duration": HAND_DURATION,
        },
    }
    if human_stiffness_floor is not None:
        meta["human_stiffness_floor"] = human_stiffness_floor
    if cooperative_overrides:
        meta["cooperative_overrides"] = dict(cooperative_overrides)
    loop = LoopConfig(duration=duration, command_delay=delay)
    log = run_loop(robot, ctrl, plant, loop, lambda t, p: {"mode": "cooperative"}, meta, progress)
    return log, hand


def run_name(kind: str, human_stiffness: float, delay: int) -> str:
    return f"{kind}_kh{human_stiffness:g}_d{delay}"


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Every controller at every (human stiffness, delay): logs, plot, summary, table."""
    if robot_name != "planar4":
        raise UnsupportedRobotError("the cooperative scenario runs on planar4")
    robot = wbc.load_robot(robot_name)
    stiffnesses = QUICK_STIFFNESSES if quick else HUMAN_STIFFNESSES
    conditions = [(k_h, d) for d in DELAYS for k_h in stiffnesses]
    results: dict[str, dict[tuple[float, int], dict]] = {kind: {} for kind in CONTROLLERS}
    files = []
    ticks = int(DURATION / DEFAULT_PERIOD) * len(conditions) * len(CONTROLLERS)
    with progress_bar(ticks, "cooperative", progress) as advance:
        for k_h, d in conditions:
            for kind in CONTROLLERS:
                log, hand = simulate(
                    robot, kind, k_h, method=method, progress=advance, plant_kind=plant, delay=d
                )
                files.append(log.save(out_dir / f"{run_name(kind, k_h, d)}.npz"))
                arrays = log.arrays()
                run = energy_and_effort(robot, arrays, hand, d)
                results[kind][(k_h, d)] = run | {"t": arrays["t"]}
    matters = switch_matters(results, conditions)
    files.append(
        plots.cooperative_figure(
            results, stiffnesses, DELAYS, matters, HAND_DURATION, out_dir / "cooperative.png"
        )
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "virtual_mass": VIRTUAL_MASS,
        "servo_gain": SERVO_GAIN,
        "low_damping": LOW_DAMPING,
        "nominal_damping": NOMINAL_DAMPING,
        "high_damping": HIGH_DAMPING,
        "unstable_energy": UNSTABLE_ENERGY,
        "switch_matters": [f"kh{k:g}_d{d}" for k, d in matters],
        "runs": {
            kind: {
                f"kh{k:g}_d{d}": {n: v for n, v in r.items() if n not in ("energy", "t")}
                for (k, d), r in per.items()
            }
            for kind, per in results.items()
        },
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    return ScenarioResult("cooperative", summary, table(results, conditions, plant), tuple(files))
