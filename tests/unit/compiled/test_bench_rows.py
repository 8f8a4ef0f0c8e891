"""``wbc bench``'s rows of the core's kernels: beside their Python references, same outputs."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

import wbc
from wbc.bench import compiled_parts
from wbc.bench.harness import Variant
from wbc.bench.trajectories import make_trajectory, safety_problems


def _rows(robot: wbc.Robot) -> dict[str, Variant]:
    trajectory = make_trajectory(robot, ticks=10)
    problems = safety_problems(robot, trajectory)
    return {v.name: v for v in compiled_parts.compiled_part_variants(robot, trajectory, problems)}


def test_rows_compute_what_their_python_twins_compute(core: ModuleType, planar4: wbc.Robot) -> None:
    rows = _rows(planar4)
    assert sorted(rows) == sorted(
        [
            f"part:{kernel}, {side}"
            for kernel in ("kinematics", "kkt kernel")
            for side in ("python", "compiled")
        ]
        + ["part:one-call tick, core"]
    )
    for k in range(10):
        J_py, Jc_py = rows["part:kinematics, python"].tick(k)
        J_c, Jc_c = rows["part:kinematics, compiled"].tick(k)
        assert np.abs(J_py - J_c).max() <= 1e-12 and np.abs(Jc_py - Jc_c).max() <= 1e-12
        reference = rows["part:kkt kernel, python"].tick(k)
        qdot = rows["part:kkt kernel, compiled"].tick(k)[0]
        assert np.abs(reference.qdot - qdot).max() <= 1e-10 * max(1.0, np.abs(qdot).max())


def test_no_rows_without_the_core(monkeypatch: pytest.MonkeyPatch, planar4: wbc.Robot) -> None:
    monkeypatch.setattr(compiled_parts, "load_core", lambda: None)
    trajectory = make_trajectory(planar4, ticks=10)
    assert compiled_parts.compiled_part_variants(planar4, trajectory, []) == []


def test_core_tick_row_runs_the_bench_ticks_in_the_core(
    core: ModuleType, planar4: wbc.Robot
) -> None:
    """The core-only row's calls are real ticks: every one runs (code 0), none declines."""
    row = _rows(planar4)["part:one-call tick, core"]
    assert [row.tick(k) for k in range(10)] == [0] * 10
