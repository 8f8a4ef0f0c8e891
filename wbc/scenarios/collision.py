"""The paper's collision experiment (Section 6.2, Fig. 6) on the simulated 4-DOF planar arm.

Setup (the paper's, with what it leaves open fixed here):

* EE task ``ṗ_o = (2.5, 0) m/s`` prescribed every tick (``task_velocity``); the arm starts at
  :data:`START_Q`, already moving with the task (``q̇ = J^I ṗ_o``, Eq. 47).
* The forearm is a vertical capsule (radius 4 cm) standing still where the tip of link 2
  (the origin of joint 3, the paper's equivalent point) will pass when its speed reaches
  :data:`IMPACT_SPEED` = 0.89 m/s: it is placed from an obstacle-free rehearsal of the same
  closed loop, one link-plus-forearm radius ahead of the tip along its velocity (head-on).
* The forearm (:mod:`wbc.scenarios.forearm`) is by default the **predicted** one of ISO/TS
  15066 Annex A (2 kg, a linear 40 N/mm surface) held by the person with a relaxed arm's
  stiffness; ``forearm="paper-fit"`` is the forearm **fitted to the paper's 67.78 N** (a
  Hunt–Crossley surface, ``n = 1.5``, ``α = 0.4 s/m``, held almost free).
* Three runs: ``no_reaction`` (``react_to_contacts=False``: the EE task alone, Eq. 47),
  ``reaction_1`` and ``reaction_2`` (Eqs. 41 and 45 with the contact admittances of
  :data:`REACTION_SETS`).

Calibration of the fitted forearm only: its surface stiffness ``k`` was found once by
bisection on ``log k`` over the no-reaction run (:func:`calibrate_stiffness`) so that the
peak is the paper's 67.78 N, and frozen as :data:`FOREARM_STIFFNESS`; the test re-runs the
no-reaction case with the constant and checks the peak. The predicted forearm is not fitted
to anything; the 1-D two-mass bound ``v √(k μ)`` (:func:`ideal_peak`) is what it predicts
for a spring hit head-on, before any controller acts.

Pain threshold: :data:`PAIN_THRESHOLD` = 50 N, the usual reading of Yamada et al.'s
"unified pain tolerance limit" (the paper's ref. [25]). ISO/TS 15066 allows more on the
forearm (160 N quasi-static, 320 N transient); 50 N is the conservative reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig
from wbc.errors import InvalidInputError
from wbc.scenarios import collision_report, plots
from wbc.scenarios.collision_arm import (
    AFTER_IMPACT,
    ARMS,
    CONTACT_LINK,
    FOREARM_ALPHA,
    FOREARM_EXPONENT,
    FOREARM_HOLD_DAMPING,
    FOREARM_HOLD_STIFFNESS,
    FOREARM_LABEL,
    FOREARM_MASS,
    FOREARM_RADIUS,
    FOREARM_SOFT,
    FOREARM_STIFFNESS,
    IMPACT_SPEED,
    PAIN_THRESHOLD,
    PAPER_PEAK_NO_REACTION,
    REACTION_SETS,
    RELEASE_HOLD,
    START_Q,
    TASK_VELOCITY,
    Arm,
    CollisionSetup,
    arm_of,
    collision_controller,
    forearm_obstacle,
    ideal_peak,
    initial_velocity,
    load_arm,
    task_inputs,
)
from wbc.scenarios.collision_metrics import (
    IMPACT_WINDOW,
    RELEASE_FORCE,
    RELEASE_QUIET,
    RESTRIKE_FLOOR,
    RESTRIKE_LIMIT,
    run_metrics,
)
from wbc.scenarios.collision_observer import MASS_ERROR_SWEEP, observer_runs
from wbc.scenarios.collision_run import (
    calibrate_stiffness,
    collision_setup,
    place_forearm,
    simulate_run,
)
from wbc.scenarios.forearm import DEFAULT_FOREARM, forearm_named
from wbc.scenarios.provenance import collects_runs
from wbc.scenarios.result import ScenarioResult, progress_bar, write_summary
from wbc.simulation import Plant, PlantConfig

__all__ = [
    "AFTER_IMPACT",
    "ARMS",
    "CONTACT_LINK",
    "FOREARM_ALPHA",
    "FOREARM_EXPONENT",
    "FOREARM_HOLD_DAMPING",
    "FOREARM_HOLD_STIFFNESS",
    "FOREARM_LABEL",
    "FOREARM_MASS",
    "FOREARM_RADIUS",
    "FOREARM_SOFT",
    "FOREARM_STIFFNESS",
    "IMPACT_SPEED",
    "IMPACT_WINDOW",
    "MASS_ERROR_SWEEP",
    "PAIN_THRESHOLD",
    "PAPER_PEAK_NO_REACTION",
    "REACTION_SETS",
    "RELEASE_FORCE",
    "RELEASE_HOLD",
    "RELEASE_QUIET",
    "RESTRIKE_FLOOR",
    "RESTRIKE_LIMIT",
    "START_Q",
    "TASK_VELOCITY",
    "Arm",
    "CollisionSetup",
    "arm_of",
    "calibrate_stiffness",
    "collision_controller",
    "collision_setup",
    "forearm_obstacle",
    "ideal_peak",
    "initial_velocity",
    "load_arm",
    "observer_runs",
    "place_forearm",
    "reproduce",
    "run_metrics",
    "simulate_run",
    "task_inputs",
]


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
    sensing: str = "ideal",
    forearm: str = DEFAULT_FOREARM,
) -> ScenarioResult:
    """Fig. 6: the three runs, their logs, the plot and the summary, under ``out_dir``.

    ``forearm``: ``"iso"`` (predicted, default) or ``"paper-fit"`` (fitted to the paper's
    67.78 N), :mod:`wbc.scenarios.forearm`. Unless ``quick``, the sensitivity of the peaks
    to the tissue and hold stiffness is plotted too (:mod:`wbc.scenarios.collision_report`).

    ``quick`` only skips the observer's model-error sweep: every run lasts
    :data:`AFTER_IMPACT` past the impact, which the re-strike check needs.
    ``sensing="observer"`` also reruns the three with contacts estimated from the joint
    torques (``*_observer.npz``) and compares them with ideal sensing
    (:mod:`wbc.estimation.comparison`); ideal sensing stays the default.
    """
    if sensing not in ("ideal", "observer"):
        raise InvalidInputError(f"unknown sensing {sensing!r}: use ideal or observer")
    chosen = forearm_named(forearm)
    robot = load_arm(robot_name)
    setup = collision_setup(robot, method, plant)
    after = AFTER_IMPACT
    runs = (
        [("no_reaction", False, 1.0, 100.0, False)]
        + [(f"reaction_{i}", True, m, c, False) for i, (m, c) in enumerate(REACTION_SETS, start=1)]
        + [
            (f"reaction_{i}_clip", True, m, c, True)
            for i, (m, c) in enumerate(REACTION_SETS, start=1)
        ]
    )
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(runs)
    logs, metrics, files = [], {}, []
    with progress_bar(ticks, "collision", progress) as advance:
        for name, react, m_c, c_c, clip in runs:
            log = simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=after,
                progress=advance,
                plant_kind=plant,
                clip_onset=clip,
                forearm=chosen,
            )
            files.append(log.save(out_dir / f"{name}.npz"))
            arrays = log.arrays()
            logs.append((name, arrays))
            metrics[name] = run_metrics(arrays, robot) | {
                "contact_mass": m_c if react else None,
                "contact_damping": c_c if react else None,
            }
    comparison: dict[str, dict] = {}
    if sensing == "observer":
        observer_rows, comparison, observer_files = observer_runs(
            robot,
            setup,
            [run[:4] for run in runs if not run[4]],
            dict(logs),
            method,
            after,
            plant,
            out_dir,
            progress,
            quick,
            chosen,
        )
        files += observer_files
    no_reaction = logs[0][1]
    impact = metrics["no_reaction"]["impact_time"]
    k = int(np.argmin(np.abs(no_reaction["t"] - impact)))
    drawn = Plant(
        robot,
        no_reaction["q"][k],  # the arm at impact, for the figure
        config=PlantConfig(link_shape=arm_of(robot).link_shape),
    )
    arm = drawn.geometry.segments(_placed(drawn))
    labels = (
        [f"no reaction ({chosen.label})"]
        + [
            f"reaction {i}: M_c={m:g} kg, C_c={c:g} N·s/m"
            for i, (m, c) in enumerate(REACTION_SETS, start=1)
        ]
        + [f"reaction {i}, onset clipped" for i in range(1, len(REACTION_SETS) + 1)]
    )
    files.append(
        plots.collision_figure(
            [(lab, arr) for lab, (_, arr) in zip(labels, logs, strict=True)],
            impact,
            PAIN_THRESHOLD,
            PAPER_PEAK_NO_REACTION,
            arm,
            forearm_obstacle(setup, forearm=chosen).to_dict(),
            no_reaction["ee_pos"],
            out_dir / "fig6_collision_force.png",
        )
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "pain_threshold": PAIN_THRESHOLD,
        "forearm": chosen.describe(),
        "effective_mass": setup.effective_mass,
        "ideal_peak": ideal_peak(setup, chosen),
        "impact_speed_paper": IMPACT_SPEED,
        "paper_peak_no_reaction": PAPER_PEAK_NO_REACTION,
        "runs": metrics,
        "sensing": sensing,
    }
    if comparison:
        summary["observer"] = comparison
    if not quick:
        sensitivity = collision_report.sensitivity(robot, setup, chosen, method, plant)
        summary["sensitivity"] = sensitivity
        files.append(
            plots.sensitivity_figure(sensitivity, chosen.label, out_dir / "sensitivity.png")
        )
    files.append(write_summary(out_dir / "summary.json", summary))
    table = collision_report.table(
        metrics, robot, setup, chosen, plant, _release_rule(), summary.get("sensitivity")
    )
    if sensing == "observer":
        table += observer_rows
    return ScenarioResult("collision", summary, tuple(table), tuple(files))


def _release_rule() -> str:
    rule = (
        ContactReleaseConfig()
        if RELEASE_HOLD is None
        else ContactReleaseConfig(hold_time=RELEASE_HOLD)
    )
    default = " (controller default)" if RELEASE_HOLD is None else ""
    return f"{rule.force_threshold:g} N for {rule.hold_time * 1e3:g} ms{default}"


def _placed(plant: Plant):
    """The plant's data with placements at its current ``q`` (for drawing)."""
    plant.ee_position()  # forward kinematics + frames on the plant's own data
    return plant.data
