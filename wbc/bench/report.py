"""Benchmark output: a markdown report, the JSON file and the µs-per-tick-vs-DOF plot."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: Row groups in print order, with the heading each gets.
GROUPS = (
    ("tick", "whole `UnifiedController.step()`"),
    ("solve", "safety-priority solve alone"),
    ("peer", "pink `solve_ik`"),
    ("parts", "part of a `kkt` tick"),
)


def _us(value: float) -> str:
    return f"{value:.1f}" if value < 100 else f"{value:.0f}"


def _sci(value: float | None) -> str:
    return "—" if value is None else f"{value:.1e}"


def header(results: dict[str, Any]) -> list[str]:
    """Machine, load, library versions and timing method, one bullet each."""
    machine, timing = results["machine"], results["timing"]
    versions = ", ".join(f"{k} {v}" for k, v in results["versions"].items() if v)
    load = machine.get("load_average")
    load_end = machine.get("load_average_end")
    loads = "n/a" if load is None else f"{load[0]:.2f} at start"
    if load_end is not None:
        loads += f", {load_end[0]:.2f} at end"
    # The benchmark is itself one busy process, so by its end it adds ~1 to the load average:
    # other work shows as ≥ 1 before it starts or ≥ 2 at its end.
    loaded = (load is not None and load[0] >= 1.0) or (load_end is not None and load_end[0] >= 2.0)
    warning = []
    if loaded:
        warning.append(
            f"- **Taken under load** (other work on {machine['cores']} cores: 1-min load "
            "average ≥ 1 at start or ≥ 2 at end, the benchmark itself counting 1): "
            "absolute figures are inflated; the rows of one robot were interleaved, so their "
            "ratios are fair."
        )
    return warning + [
        f"- Machine: {machine['cpu']}, {machine['cores']} cores, {machine['system']}, "
        f"Python {machine['python']}; 1-min load average {loads}.",
        f"- Versions: {versions}.",
        f"- Method: {timing['rounds']} rounds × {timing['ticks']} ticks, rows interleaved in "
        f"chunks of {timing['chunk']} ticks, {timing['warmup']} warm-up ticks per row excluded, "
        "`gc` disabled, `perf_counter_ns` per tick.",
    ]


def summary_table(results: dict[str, Any]) -> list[str]:
    """Median µs per tick (p99 in brackets): one line per (group, method), one column per robot."""
    robots = results["robots"]
    names = list(robots)
    lines = [
        "| what is timed | method | "
        + " | ".join(f"{n} ({robots[n]['dof']})" for n in names)
        + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for group, label in GROUPS:
        methods: list[str] = []
        if group not in robots[names[0]]["rows"]:
            continue
        for name in names:
            methods += [m for m in robots[name]["rows"][group] if m not in methods]
        for method in methods:
            cells = []
            for name in names:
                row = robots[name]["rows"][group].get(method)
                cells.append(
                    "—" if row is None else f"{_us(row['median_us'])} [{_us(row['p99_us'])}]"
                )
            lines.append(f"| {label} | `{method}` | " + " | ".join(cells) + " |")
    return lines


def detail_table(name: str, robot: dict[str, Any]) -> list[str]:
    """Every figure of every row on one robot."""
    contact = robot["contact"]
    lines = [
        f"**{name}** — {robot['dof']} DOF, m = {robot['m']}, EE `{robot['ee_frame']}`, contact on "
        f"link `{contact['link']}` (axes {contact['axes']}, {contact['upstream_joints']} upstream "
        f"joints); minimiser unique: {'yes' if robot['unique_minimiser'] else 'no (ε picks it)'}.",
        "",
        "| what is timed | method | median µs | p99 µs | round medians µs | contact residual "
        "| task residual | gap to kkt (max) | × faster than pink | × faster than pink+contact |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for group, label in GROUPS:
        for method, row in robot["rows"].get(group, {}).items():
            spread = f"{_us(row['rounds']['min_us'])}–{_us(row['rounds']['max_us'])}"
            speedup = row.get("speedup_vs_pink")
            alike = row.get("speedup_vs_pink_contact")
            lines.append(
                f"| {label} | `{method}` | {_us(row['median_us'])} | {_us(row['p99_us'])} | "
                f"{spread} | {_sci(row['contact_residual'])} | {_sci(row['task_residual'])} | "
                f"{_sci(row['rel_gap_to_kkt'])} | "
                f"{'—' if speedup is None else f'{speedup:.1f}×'} | "
                f"{'—' if alike is None else f'{alike:.1f}×'} |"
            )
    return lines


def markdown(results: dict[str, Any]) -> str:
    """The whole report: header, the summary table, one detail table per robot."""
    lines = header(results)
    lines += ["", "Median µs per tick [p99]:", ""] + summary_table(results)
    lines += [
        "",
        "`pink:<solver>`: a simpler job (unconstrained IK velocity, no contact "
        "constraint); `pink+contact:<solver>`: like for like with the solve (the same "
        "task, ε and contact constraint as a hard equality, pink `constraints=[...]`; no "
        "admittance, no joint bounds).",
    ]
    for name, robot in results["robots"].items():
        lines += [""] + detail_table(name, robot)
    return "\n".join(lines) + "\n"


def write_json(results: dict[str, Any], path: str | Path) -> None:
    Path(path).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


def plot(results: dict[str, Any], path: str | Path) -> None:
    """µs per tick vs DOF, log-y: whole tick (left) and solve alone (right), pink on both."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots = sorted(results["robots"].values(), key=lambda r: r["dof"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    for ax, (group, label) in zip(axes, GROUPS[:2], strict=True):
        for kind in (group, "peer"):
            methods: list[str] = []
            for robot in robots:
                methods += [m for m in robot["rows"][kind] if m not in methods]
            for index, method in enumerate(methods):
                points = [
                    (r["dof"], r["rows"][kind][method]["median_us"])
                    for r in robots
                    if method in r["rows"][kind]
                ]
                style = {"color": "black", "linestyle": ":", "marker": "s^v"[index % 3]}
                if kind != "peer":
                    style = {"marker": "o", "linestyle": "-" if index < 10 else "--"}
                ax.plot(*zip(*points, strict=True), label=method, **style)
        ax.set_yscale("log")
        ax.set_xlabel("degrees of freedom")
        ax.set_title(label.replace("`", ""))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    axes[0].set_ylabel("median µs per tick")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def short_summary(results: dict[str, Any]) -> str:
    """The terminal default: median µs per tick of each row, one line per robot and group."""
    machine = results["machine"]
    load = machine.get("load_average")
    lines = [
        f"median µs per tick on {machine['cpu']}, {machine['cores']} cores"
        + ("" if load is None else f" (1-min load {load[0]:.2f} at start)")
    ]
    for name, robot in results["robots"].items():
        lines.append(f"{name} ({robot['dof']} DOF):")
        for group, label in GROUPS:
            rows = robot["rows"].get(group, {})
            if rows:
                cells = ", ".join(f"{m} {_us(r['median_us'])}" for m, r in rows.items())
                lines.append(f"  {label.replace('`', '')}: {cells}")
    lines.append("(--full prints the whole markdown report: p99, spreads, accuracy, speed-ups)")
    return "\n".join(lines) + "\n"
