"""Markdown tables of the body model and its speed limits (printed into ``docs/iso15066.md``)."""

from __future__ import annotations

import math

from wbc.safety.body_model import BODY_MODEL
from wbc.safety.effective_mass import speed_limit

#: Robot effective masses (kg) of the speed-limit table.
ROBOT_MASSES = (0.5, 1.0, 2.0, 5.0, 10.0, math.inf)


def body_model_table() -> str:
    """Tables A.2 and A.3 as one markdown table, one row per region."""
    lines = [
        "| region (key) | quasi-static F (N) | transient F (N) | k (N/mm) | m_H (kg) |",
        "|---|---|---|---|---|",
    ]
    for key, r in BODY_MODEL.items():
        transient = "not allowed" if r.transient_force is None else f"{r.transient_force:g}"
        lines.append(
            f"| {r.description} (`{key}`) | {r.quasi_static_force:g} | {transient} "
            f"| {r.stiffness / 1e3:g} | {r.human_mass:g} |"
        )
    return "\n".join(lines)


def speed_limit_table(masses: tuple[float, ...] = ROBOT_MASSES) -> str:
    """``v_max`` (m/s) of a transient contact per region and robot effective mass ``m_u``."""
    head = " | ".join("∞" if math.isinf(m) else f"{m:g}" for m in masses)
    lines = [f"| region | {head} |", "|---|" + "---|" * len(masses)]
    for key in BODY_MODEL:
        cells = " | ".join(f"{speed_limit(key, m):.3f}" for m in masses)
        lines.append(f"| `{key}` | {cells} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(body_model_table())
    print()
    print(speed_limit_table())
