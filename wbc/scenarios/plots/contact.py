"""The contact experiments' figures: the collision (Fig. 6), its sensitivity, the sweep, resume."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from wbc.scenarios.plots.style import COLORS, draw_arm, plt, save_figure


def collision_figure(
    runs: Sequence[tuple[str, dict[str, np.ndarray]]],
    impact_time: float,
    pain_threshold: float,
    paper_peak: float,
    arm_at_impact: Sequence[tuple[np.ndarray, np.ndarray]],
    forearm: dict,
    ee_path: np.ndarray,
    path: Path,
) -> Path:
    """Fig. 6: contact force over time per run, beside the arm and forearm at impact."""
    fig, (ax_arm, ax_f) = plt.subplots(
        1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [1, 1.6]}
    )
    draw_arm(ax_arm, arm_at_impact, label="arm at impact")
    ax_arm.plot(
        ee_path[:, 0], ee_path[:, 1], "--", color="#2471a3", lw=1, label="EE path (no reaction)"
    )
    centre = np.asarray(forearm["capsule"]["a"])[:2]
    ax_arm.add_patch(
        plt.Circle(
            centre,
            forearm["capsule"]["radius"],
            color="#d68910",
            alpha=0.8,
            label="forearm (section)",
        )
    )
    ax_arm.plot(0, 0, "ks", ms=7)
    ax_arm.set_aspect("equal")
    ax_arm.set_xlabel("x (m)")
    ax_arm.set_ylabel("y (m)")
    ax_arm.set_title("Setup: link-2 tip meets the forearm")
    ax_arm.legend(loc="lower left", fontsize=8)
    ax_arm.grid(alpha=0.3)

    for (label, arrays), color in zip(runs, COLORS, strict=False):
        t_ms = (arrays["t"] - impact_time) * 1e3
        force = np.linalg.norm(arrays["contact_force"], axis=1)
        peak = float(np.max(arrays["contact_force_peak"]))
        ax_f.plot(t_ms, force, color=color, lw=1.6, label=f"{label}: peak {peak:.1f} N")
    ax_f.axhline(
        pain_threshold,
        color="k",
        ls=":",
        lw=1.2,
        label=f"pain threshold {pain_threshold:.0f} N (Yamada)",
    )
    ax_f.axhline(
        paper_peak,
        color="#c0392b",
        ls="--",
        lw=0.8,
        alpha=0.6,
        label=f"paper, no reaction: {paper_peak} N",
    )
    # The whole run: the approach, the impact and everything after it (a second strike).
    t_all = np.concatenate([arrays["t"] for _, arrays in runs])
    ax_f.set_xlim((t_all.min() - impact_time) * 1e3, (t_all.max() - impact_time) * 1e3)
    ax_f.set_xlabel("time after impact (ms)")
    ax_f.set_ylabel("contact force ‖F‖ (N)")
    ax_f.set_title("Fig. 6 — force on the forearm at 0.89 m/s")
    ax_f.legend(fontsize=8, loc="upper right")
    ax_f.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def sensitivity_figure(sensitivity: dict, forearm_label: str, path: Path) -> Path:
    """Impact peaks against the tissue stiffness and the hold stiffness (a few points)."""
    fig, (ax_k, ax_h) = plt.subplots(1, 2, figsize=(11, 4.2))
    linear = sensitivity["stiffness_unit"] == "N/m"
    k = np.asarray(sensitivity["stiffness"]) * (1e-3 if linear else 1.0)
    for name, peaks in sensitivity["peak_by_stiffness"].items():
        ax_k.plot(k, peaks, "o-", label=name.replace("_", " "))
    ax_k.axvline(sensitivity["own_stiffness"] * (1e-3 if linear else 1.0), color="k", ls=":", lw=1)
    ax_k.set_xscale("log")
    ax_k.set_xlabel("tissue stiffness " + ("(N/mm)" if linear else "(N/m^1.5)"))
    ax_k.set_ylabel("impact peak (N)")
    ax_k.set_ylim(0, None)
    ax_k.set_title("peak vs tissue stiffness (dotted: this forearm)")
    for name, peaks in sensitivity["peak_by_hold"].items():
        ax_h.plot(sensitivity["hold_stiffness"], peaks, "o-", label=name.replace("_", " "))
    ax_h.axvline(sensitivity["own_hold"], color="k", ls=":", lw=1)
    ax_h.set_xlabel("hold stiffness (N/m)")
    ax_h.set_ylim(0, None)
    ax_h.set_title("peak vs the person's hold")
    for ax in (ax_k, ax_h):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(f"Collision sensitivity, forearm {forearm_label}", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def sweep_figure(
    masses: Sequence[float],
    dampings: Sequence[float],
    peak: np.ndarray,
    saturated_ticks: np.ndarray,
    pain_threshold: float,
    path: Path,
    ideal_peak: float = float("nan"),
    forearm_label: str = "",
    later_saturated_ticks: np.ndarray | None = None,
) -> Path:
    """Fig. 7: peak force over (M_c, C_c) as a heat map and as lines, saturation marked.

    ``saturated_ticks``: per cell, the ticks with a joint at its torque limit up to the peak
    (``*``, open circles); ``later_saturated_ticks``: over the whole run (``+`` where only
    after the peak). ``ideal_peak``: the 1-D bound ``v √(k μ)`` (N), drawn beside the lines
    when finite.
    """
    later = saturated_ticks if later_saturated_ticks is None else later_saturated_ticks
    fig, (ax_h, ax_l) = plt.subplots(1, 2, figsize=(12, 4.6))
    image = ax_h.imshow(peak, origin="lower", cmap="viridis", aspect="auto")
    ax_h.set_xticks(range(len(dampings)), [f"{c:g}" for c in dampings])
    ax_h.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
    ax_h.set_xlabel("contact damping C_c (N·s/m)")
    ax_h.set_ylabel("contact mass M_c (kg)")
    for i in range(len(masses)):
        for j in range(len(dampings)):
            mark = "*" if saturated_ticks[i, j] > 0 else ("+" if later[i, j] > 0 else "")
            shade = "white" if peak[i, j] < 0.6 * peak.max() else "black"
            ax_h.text(
                j, i, f"{peak[i, j]:.0f}{mark}", ha="center", va="center", fontsize=8, color=shade
            )
    fig.colorbar(image, ax=ax_h, label="peak force (N)")
    ax_h.set_title("Fig. 7 — peak at 0.89 m/s (* saturated before the peak, + only after)")
    for i, m in enumerate(masses):
        color = plt.cm.plasma(i / max(len(masses) - 1, 1))
        ax_l.plot(dampings, peak[i], "-", color=color, label=f"M_c = {m:g} kg")
        sat = saturated_ticks[i] > 0
        ax_l.plot(np.asarray(dampings)[sat], peak[i][sat], "o", color=color, mfc="none")
    ax_l.axhline(pain_threshold, color="k", ls=":", lw=1.2, label=f"pain {pain_threshold:.0f} N")
    if np.isfinite(ideal_peak):
        ax_l.axhline(ideal_peak, color="r", ls="--", lw=1.2, label=f"1-D bound {ideal_peak:.0f} N")
    if forearm_label:
        fig.suptitle(f"forearm: {forearm_label}", fontsize=9)
    ax_l.set_xscale("log")
    ax_l.set_xlabel("contact damping C_c (N·s/m)")
    ax_l.set_ylabel("peak force (N)")
    ax_l.set_ylim(0, None)
    ax_l.set_title("open circles: servo saturated before the peak")
    ax_l.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_l.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return save_figure(fig, path)


def resume_figure(
    logs: dict[str, dict[str, np.ndarray]],
    hold_start: float,
    hold_end: float,
    v_max: float,
    path: Path,
) -> Path:
    """Hold force and EE speed over time, variable stiffness vs time-indexed tracker."""
    fig, (ax_f, ax_v) = plt.subplots(1, 2, figsize=(12, 4.4))
    labels = {
        "variable_stiffness": "variable stiffness (time-free, reseeded)",
        "kept_state": "variable stiffness, state kept while held",
        "tracker": "time-indexed tracker (quintic)",
    }
    colors = (COLORS[1], COLORS[4], COLORS[0])
    for (name, arrays), color in zip(logs.items(), colors, strict=False):
        t = arrays["t"]
        ax_f.plot(
            t, np.linalg.norm(arrays["ee_force"], axis=1), color=color, label=labels.get(name, name)
        )
        ax_v.plot(
            t,
            np.linalg.norm(arrays["ee_vel"][:, :3], axis=1),
            color=color,
            label=labels.get(name, name),
        )
    for ax in (ax_f, ax_v):
        ax.axvspan(hold_start, hold_end, color="#d5d8dc", alpha=0.6, label="EE held")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    ax_v.axhline(v_max, color="k", ls=":", label="v_max")
    ax_f.set_ylabel("force of the hand on the EE (N)")
    ax_f.set_title("force while held")
    ax_v.set_ylabel("EE speed (m/s)")
    ax_v.set_title("speed: resume after release")
    ax_f.legend(fontsize=8)
    ax_v.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
