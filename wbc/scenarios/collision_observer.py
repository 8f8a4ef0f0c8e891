"""The collision runs again with contacts estimated from joint torques (``--sensing observer``).

:func:`observer_runs` reruns the three runs of Fig. 6 with the momentum observer's shipped
set-up (:class:`~wbc.estimation.sensed.SensingConfig`) and compares each with its ideal-sensing
twin (:mod:`wbc.estimation.comparison`: over the whole run and over the strike alone);
unless ``quick``, reaction 1 again for the model errors of :data:`MASS_ERROR_SWEEP`.
"""

from __future__ import annotations

import math
from pathlib import Path

from wbc.controller.config import DEFAULT_PERIOD
from wbc.estimation.comparison import STRIKE_WINDOW, compare_sensing
from wbc.estimation.estimator import EstimatorConfig
from wbc.estimation.sensed import SensingConfig
from wbc.scenarios.collision_arm import REACTION_SETS
from wbc.scenarios.collision_run import simulate_run
from wbc.scenarios.result import TableRow, progress_bar

#: The strike's window in the rows (ms): :data:`wbc.estimation.comparison.STRIKE_WINDOW`.
STRIKE_MS = 1e3 * STRIKE_WINDOW
#: Model mass errors of the observer sweep (signed; thresholds set for each one's size).
MASS_ERROR_SWEEP = (0.0, 0.02, -0.02, -0.05, 0.10, -0.10)


def _fmt(value: float, unit: str = "", digits: int = 1) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}{unit}"


def observer_runs(
    robot, setup, runs, ideal_logs, method, after, plant, out_dir, progress, quick, forearm
) -> tuple[list[TableRow], dict[str, dict], list[Path]]:
    """The runs again with observer sensing, their logs and the comparison rows.

    The shipped set-up (:class:`~wbc.estimation.sensed.SensingConfig`): the estimator's
    masses 5 % heavy, a believed friction the plant lacks, torque noise, thresholds for 5 %.
    Unless ``quick``, reaction 1 is rerun for the model errors of :data:`MASS_ERROR_SWEEP`.
    """
    config = SensingConfig()
    # The three runs of Fig. 6 (the onset-clipped variants are not rerun).
    runs = [run[:4] for run in runs if not (len(run) > 4 and run[4])]
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(runs)
    rows: list[TableRow] = []
    comparison: dict[str, dict] = {}
    files: list[Path] = []
    with progress_bar(ticks, "collision (observer)", progress) as advance:
        for name, react, m_c, c_c in runs:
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
                sensing=config,
                forearm=forearm,
            )
            files.append(log.save(out_dir / f"{name}_observer.npz"))
            comparison[name] = compare_sensing(ideal_logs[name], log.arrays())
    comparison["config"] = config.describe()
    label = {"no_reaction": "no reaction"} | {
        f"reaction_{i}": f"reaction {i}" for i in range(1, len(REACTION_SETS) + 1)
    }
    for name, *_ in runs:
        c = comparison[name]
        rows.append(
            TableRow(
                f"observer, {label[name]}: peak force, ideal → observer (N)",
                "—",
                f"{c['ideal_peak_force']:.1f} → {c['observer_peak_force']:.1f}"
                f" ({100 * (c['peak_ratio'] - 1):+.0f} %)",
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: detection delay (ms)",
                "—",
                _fmt(1e3 * c["detection_delay"]),
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: right link / point error / force error (median)",
                "—",
                f"{100 * c.get('right_link_share', math.nan):.0f} % / "
                f"{1e3 * c.get('point_error_median', math.nan):.1f} mm / "
                f"{c.get('force_error_median', math.nan):.1f} N",
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: the strike alone (first {STRIKE_MS:g} ms): right link "
                "/ point error / force error (median)",
                "—",
                f"{100 * c.get('right_link_share_strike', math.nan):.0f} % / "
                f"{1e3 * c.get('point_error_median_strike', math.nan):.1f} mm / "
                f"{c.get('force_error_median_strike', math.nan):.1f} N",
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: re-strikes ideal / observer (largest, N)",
                "—",
                f"{c['ideal_restrikes']} ({c['ideal_restrike_peak']:.1f}) / "
                f"{c['observer_restrikes']} ({c['observer_restrike_peak']:.1f})",
            )
        )
        rows.append(
            TableRow(f"observer, {label[name]}: false detections", "0", f"{c['false_detections']}")
        )
    if not quick:
        # Reaction 1 under other model errors, thresholds set for each error's size.
        name, react, m_c, c_c = runs[1]
        sweep = {}
        for error in MASS_ERROR_SWEEP:
            sweep_config = SensingConfig(
                mass_error=error, estimator=EstimatorConfig(mass_error=abs(error))
            )
            log = simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=after,
                plant_kind=plant,
                sensing=sweep_config,
                forearm=forearm,
            )
            c = compare_sensing(ideal_logs[name], log.arrays())
            sweep[f"{error:+.2f}"] = c
            rows.append(
                TableRow(
                    f"observer, reaction 1, model masses {100 * error:+.0f} %: delay / peak / "
                    "false detections",
                    "—",
                    f"{_fmt(1e3 * c['detection_delay'])} ms / {c['observer_peak_force']:.1f} N / "
                    f"{c['false_detections']}",
                )
            )
        comparison["mass_error_sweep"] = sweep
    return rows, comparison, files
