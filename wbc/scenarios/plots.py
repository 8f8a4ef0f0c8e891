"""The paper's figures, redrawn from run logs (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from wbc._optional import require

require("matplotlib", "the scenario plots").use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = ("#c0392b", "#2471a3", "#229954", "#8e44ad", "#d68910", "#17a589", "#566573")


def _save(fig: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def draw_arm(
    ax: plt.Axes,
    q_segments: Sequence[tuple[np.ndarray, np.ndarray]],
    color: str = "#566573",
    alpha: float = 1.0,
    label: str | None = None,
) -> None:
    """Planar arm as thick segments with joint dots (x-y plane)."""
    for i, (a, b) in enumerate(q_segments):
        ax.plot(
            [a[0], b[0]],
            [a[1], b[1]],
            "-",
            color=color,
            lw=5,
            alpha=alpha,
            solid_capstyle="round",
            label=label if i == 0 else None,
        )
        ax.plot(a[0], a[1], "o", color="white", ms=4, mec=color, alpha=alpha)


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
    return _save(fig, path)


def sweep_figure(
    masses: Sequence[float],
    dampings: Sequence[float],
    peak: np.ndarray,
    saturated_ticks: np.ndarray,
    pain_threshold: float,
    path: Path,
    ideal_peak: float = float("nan"),
    forearm_label: str = "",
) -> Path:
    """Fig. 7: peak force over (M_c, C_c) as a heat map and as lines, saturation marked.

    ``ideal_peak``: the 1-D bound ``v √(k μ)`` (N), drawn beside the lines when finite.
    """
    fig, (ax_h, ax_l) = plt.subplots(1, 2, figsize=(12, 4.6))
    image = ax_h.imshow(peak, origin="lower", cmap="viridis", aspect="auto")
    ax_h.set_xticks(range(len(dampings)), [f"{c:g}" for c in dampings])
    ax_h.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
    ax_h.set_xlabel("contact damping C_c (N·s/m)")
    ax_h.set_ylabel("contact mass M_c (kg)")
    for i in range(len(masses)):
        for j in range(len(dampings)):
            mark = "*" if saturated_ticks[i, j] > 0 else ""
            shade = "white" if peak[i, j] < 0.6 * peak.max() else "black"
            ax_h.text(
                j, i, f"{peak[i, j]:.0f}{mark}", ha="center", va="center", fontsize=8, color=shade
            )
    fig.colorbar(image, ax=ax_h, label="peak force (N)")
    ax_h.set_title("Fig. 7 — peak force at 0.89 m/s (* = torque saturation)")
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
    ax_l.set_title("open circles: servo saturated during the impact")
    ax_l.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_l.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return _save(fig, path)


def autonomous_figures(
    arrays: dict[str, np.ndarray],
    start: np.ndarray,
    goal: np.ndarray,
    per_axis_pos: np.ndarray,
    per_axis_vel: np.ndarray,
    s_trapezoid: np.ndarray,
    s_quintic: np.ndarray,
    v_max: float,
    out_dir: Path,
) -> list[Path]:
    """Fig. 2 (per-axis progress, synchronised vs per-axis limits) and Fig. 3 (profiles)."""
    t = arrays["t"]
    m = goal.size
    offset = goal - start
    p = arrays["ee_pos"][:, :m]
    axes_names = "xyz"
    fig, (ax_s, ax_n) = plt.subplots(1, 2, figsize=(12, 4.4))
    for i in range(m):
        if abs(offset[i]) < 1e-9:
            continue
        ax_s.plot(
            t,
            (p[:, i] - start[i]) / offset[i],
            color=COLORS[i],
            lw=(4.0, 2.5, 1.2)[i],
            alpha=0.7 if i == 0 else 1.0,
            label=f"{axes_names[i]}: Eq. 15 (synchronised)",
        )
        ax_s.plot(
            t,
            per_axis_pos[:, i] / offset[i],
            color=COLORS[i],
            ls="--",
            lw=1.2,
            label=f"{axes_names[i]}: v_max per axis",
        )
    ax_s.set_xlabel("time (s)")
    ax_s.set_ylabel("progress of each axis (p_i − p_i,0)/Δp_i")
    ax_s.set_title("Fig. 2 — automatic multi-axis synchronisation")
    ax_s.legend(fontsize=8)
    ax_s.grid(alpha=0.3)
    speed = np.linalg.norm(arrays["ee_vel"][:, :m], axis=1)
    ax_n.plot(t, speed, color=COLORS[1], lw=1.8, label="Eq. 15: ‖ṗ‖ (plant)")
    ax_n.plot(
        t,
        np.linalg.norm(per_axis_vel, axis=1),
        color=COLORS[0],
        ls="--",
        label="v_max per axis: ‖ṗ‖",
    )
    ax_n.axhline(v_max, color="k", ls=":", label=f"v_max = {v_max} m/s")
    ax_n.set_xlabel("time (s)")
    ax_n.set_ylabel("EE speed (m/s)")
    ax_n.set_title("speed norm")
    ax_n.legend(fontsize=8)
    ax_n.grid(alpha=0.3)
    fig.tight_layout()
    first = _save(fig, out_dir / "fig2_synchronisation.png")

    distance = float(np.linalg.norm(offset))
    s = (p - start) @ (offset / distance)
    fig, (ax_p, ax_v) = plt.subplots(1, 2, figsize=(12, 4.4))
    for label, curve, color in (
        ("variable stiffness (plant)", s, COLORS[1]),
        ("trapezoidal", s_trapezoid, COLORS[0]),
        ("5th-order polynomial", s_quintic, COLORS[2]),
    ):
        ax_p.plot(t, curve, color=color, lw=1.8, label=label)
        ax_v.plot(t, np.gradient(curve, t), color=color, lw=1.8, label=label)
    ax_p.set_xlabel("time (s)")
    ax_p.set_ylabel("distance travelled (m)")
    ax_p.set_title("Fig. 3 — position")
    ax_v.axhline(v_max, color="k", ls=":", label="v_max")
    ax_v.set_xlabel("time (s)")
    ax_v.set_ylabel("speed along the path (m/s)")
    ax_v.set_title("Fig. 3 — velocity")
    for ax in (ax_p, ax_v):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return [first, _save(fig, out_dir / "fig3_profiles.png")]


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
    return _save(fig, path)


def cooperative_figure(
    results: dict,
    stiffnesses: Sequence[float],
    delays: Sequence[int],
    matters: Sequence[tuple[float, int]],
    hand_duration: float,
    path: Path,
) -> Path:
    """Energy over time where the switch matters; energy left at the end over ``k_h``, delay.

    ``results[kind][(k_h, delay)]`` holds ``t``, ``energy`` and ``energy_final``.
    """
    labels = {
        "fixed_low": "fixed low damping",
        "fixed_nominal": "fixed nominal c_0",
        "no_switch": "C_vi, no switch",
        "switch_only": "Eq. 6, no tank",
        "scheme": "scheme (Eq. 6 + tank, defaults)",
        "stiff_tank": "scheme, tank_stiffness=None",
        "fixed_high": "fixed high damping",
    }
    fig, (ax_e, ax_f) = plt.subplots(1, 2, figsize=(12, 4.4))
    shown = matters[0] if matters else (stiffnesses[-1], delays[0])
    for (kind, per), color in zip(results.items(), COLORS, strict=False):
        r = per[shown]
        ax_e.semilogy(r["t"], np.maximum(r["energy"], 1e-9), color=color, label=labels[kind])
        for d, style in zip(delays, ("o-", "s--", "^:"), strict=False):
            ax_f.loglog(
                stiffnesses,
                [max(per[(k, d)]["energy_final"], 1e-12) for k in stiffnesses],
                style,
                color=color,
                label=f"{labels[kind]}, delay {d}",
            )
    ax_e.axvline(hand_duration, color="k", ls=":", lw=1, label="hand stops")
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("arm kinetic + hand spring energy (J)")
    ax_e.set_title(f"energy, k_h = {shown[0]:g} N/m, delay {shown[1]} tick(s)")
    ax_e.legend(fontsize=7)
    ax_f.set_xlabel("human stiffness k_h (N/m)")
    ax_f.set_ylabel("energy in the last 0.3 s (J)")
    ax_f.set_title("back to rest? (the switch matters where only the scheme is low)")
    ax_f.legend(fontsize=6, ncol=2)
    for ax in (ax_e, ax_f):
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return _save(fig, path)


def unified_figure(
    arrays: dict[str, np.ndarray],
    target: np.ndarray,
    forearm: dict,
    pain_threshold: float,
    path: Path,
) -> Path:
    """Mode and δ, EE speed, contact force and distance to the target over one run."""
    t = arrays["t"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 8.5), sharex=True)
    ax = axes[0]
    ax.step(t, arrays["mode"], where="post", color=COLORS[1], label="mode H (0 coop, 1 auto)")
    ax.step(
        t,
        arrays["delta"] - 0.04,
        where="post",
        color=COLORS[2],
        lw=1,
        label="δ (1: C kept, 0: C_s)",
    )
    ax.fill_between(
        t,
        -0.1,
        1.1,
        where=arrays["contact_active"].astype(bool),
        color=COLORS[0],
        alpha=0.15,
        step="post",
        label="contact reaction active",
    )
    ax.set_ylim(-0.1, 1.1)
    ax.set_ylabel("mode, δ")
    ax.legend(fontsize=8, loc="center left", ncol=3)
    axes[1].plot(t, np.linalg.norm(arrays["ee_vel"][:, :2], axis=1), color=COLORS[1])
    axes[1].set_ylabel("EE speed (m/s)")
    axes[2].plot(
        t, np.linalg.norm(arrays["contact_force"], axis=1), color=COLORS[0], label="forearm force"
    )
    axes[2].plot(t, np.linalg.norm(arrays["ee_force"], axis=1), color=COLORS[3], label="hand force")
    axes[2].axhline(pain_threshold, color="k", ls=":", lw=1, label="pain threshold")
    on, off = forearm["active_from"], forearm["active_until"]
    axes[2].axvspan(on, off, color="#d68910", alpha=0.12, label="forearm present")
    axes[2].set_ylabel("force (N)")
    axes[2].legend(fontsize=8, loc="upper left")
    error = np.linalg.norm(arrays["ee_pos"][:, :2] - target, axis=1)
    axes[3].plot(t, np.where(arrays["mode"] == 1, error, np.nan), color=COLORS[2])
    axes[3].set_ylabel("distance to target (m)")
    axes[3].set_xlabel("time (s)")
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].set_title("Unified run: cooperative → autonomous → contact → resume")
    fig.tight_layout()
    return _save(fig, path)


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
    return _save(fig, path)
