"""The printed rows of the robustness studies (:mod:`wbc.scenarios.robustness`), per forearm."""

from __future__ import annotations

from typing import Any

from wbc.scenarios.forearm import DEFAULT_FOREARM, forearm_named
from wbc.scenarios.result import TableRow
from wbc.scenarios.robustness_run import PLANT_DT


def forearm_label(forearm: str = DEFAULT_FOREARM) -> str:
    """How the printed rows name ``forearm``: ``"ISO forearm"`` (as the other scenarios'
    rows do) or ``"paper-fit forearm, fitted to the paper's 67.78 N"``."""
    chosen = forearm_named(forearm)
    name = "ISO" if chosen.name == DEFAULT_FOREARM else chosen.name
    return f"{name} forearm, {chosen.label}" if chosen.fitted else f"{name} forearm"


def table_rows(summary: dict[str, Any]) -> list[TableRow]:
    """The printed rows of every forearm's studies, each naming the plant and the forearm."""
    rows = []
    for study in summary["forearms"].values():
        rows += study_rows(summary["plant"], study, summary["convergence_tolerance"])
    return rows


def study_rows(plant: str, study: dict[str, Any], tolerance: float) -> list[TableRow]:
    """The rows of one forearm's three studies."""
    where = f"{plant} · {study['forearm']}"
    noise = study["noise"]
    rows = []
    for label, text in (
        ("default", "sensor 0.5 N / onset 1 N"),
        ("floor", f"floor {noise['floor_level']:.2f} N"),
    ):
        n = noise[label]
        rows.append(
            TableRow(
                f"[{where}] noise {noise['noise_std']:g} N, {text}: false reactions "
                f"(before impact) per seed",
                "— (not in the paper)",
                ", ".join(
                    f"{a} ({b})"
                    for a, b in zip(
                        n["false_reactions"], n["false_reactions_before_impact"], strict=True
                    )
                ),
            )
        )
        rows.append(
            TableRow(
                f"[{where}] noise {noise['noise_std']:g} N, {text}: reaction 1 peak (N), "
                f"ideal sensing {noise['ideal']['peak_force']:.1f}",
                "—",
                ", ".join(f"{p:.1f}" if p > 0 else "never touched" for p in n["peak_force"]),
            )
        )
    for period, peaks in study["period_sweep"].items():
        rows.append(
            TableRow(
                f"[{where}] T_s = {period}: peak no reaction / reaction 1 / reaction 2 (N)",
                "—",
                " / ".join(f"{peaks[n]:.1f}" for n in ("no_reaction", "reaction_1", "reaction_2")),
            )
        )
    for name, c in study["convergence"].items():
        rows.append(
            TableRow(
                f"[{where}] plant dt {PLANT_DT:g} → {PLANT_DT / 2:g} s: {name} peak (N)",
                "—",
                f"{c['dt']:.2f} → {c['dt_half']:.2f} ({100 * c['relative_change']:.2f} %)",
                f"moves < {100 * tolerance:g} %",
            )
        )
    return rows
