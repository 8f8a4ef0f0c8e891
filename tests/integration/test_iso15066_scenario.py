"""``wbc reproduce iso15066``: unlimited, the first peak exceeds the forearm's transient limit;
limited, it stays under, and the EE still reaches its goal: with ``kkt``, whose limit scales
the task (both robots, both plants), and with ProxSuite on the planar arm, whose QP holds
the limit as inequality rows and whose runs each meet the forearm at their own hardest hit
(the Panda and the other plant on that route: README, too slow for the suite here)."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from wbc.cli import main
from wbc.simulation import REQUIRED_KEYS, load_log

TRANSIENT = 320.0  # N, ISO/TS 15066 forearm (Table A.2, x2)
QUASI_STATIC = 160.0


@pytest.fixture(
    scope="module",
    params=[
        ("planar4", "pinocchio", "kkt"),
        ("panda", "pinocchio", "kkt"),
        ("planar4", "mujoco", "kkt"),
        ("panda", "mujoco", "kkt"),
        ("planar4", "pinocchio", "proxsuite"),
    ],
    ids=lambda p: f"{p[0]}-{p[1]}-{p[2]}",
)
def planar_run(request, tmp_path_factory):
    """One ``wbc reproduce iso15066`` per robot, plant and route: its output folder and table."""
    robot, plant, method = request.param
    out = tmp_path_factory.mktemp("iso15066")
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(
            [
                "reproduce",
                "iso15066",
                "--robot",
                robot,
                "--plant",
                plant,
                "--method",
                method,
                "--out",
                str(out),
                "--no-progress",
            ]
        )
    assert code == 0
    return out / "iso15066" / f"{robot}-{plant}", buffer.getvalue()


def _route(folder) -> str:
    return json.loads((folder / "summary.json").read_text())["route"]


def test_the_logs_have_the_usual_keys(planar_run):
    folder, _ = planar_run
    for name in ("unlimited", "limited"):
        arrays, meta = load_log(folder / f"{name}.npz")
        assert set(REQUIRED_KEYS) <= set(arrays)
        assert meta["run"] == name and meta["plant"] == folder.name.split("-")[1]
        own = _route(folder) == "rows" and name == "limited"
        assert meta["placed_from"] == ("limited" if own else "unlimited")
        assert meta["obstacles"][0]["stiffness"] == pytest.approx(40e3)  # 40 N/mm
        assert meta["obstacles"][0]["mass"] == pytest.approx(2.0)


def test_unlimited_exceeds_and_limited_holds_the_transient_limit(planar_run):
    """Recomputed from the logs: anyone can check the peaks."""
    folder, _ = planar_run
    unlimited, _ = load_log(folder / "unlimited.npz")
    limited, _ = load_log(folder / "limited.npz")
    assert unlimited["contact_force_peak"].max() > TRANSIENT
    assert 0.0 < limited["contact_force_peak"].max() < TRANSIENT
    # The limiter acted in the limited run only. (While reacting to the contact, the
    # reaction alone may be over a point's limit for a few ticks: kept, and logged.)
    assert unlimited["pfl_scale"].min() == 1.0
    assert limited["pfl_scale"].min() < 1.0
    assert not unlimited["pfl_reaction_over"].any()


def test_the_ee_reaches_its_goal_in_both_runs_later_when_limited(planar_run):
    folder, _ = planar_run
    summary = json.loads((folder / "summary.json").read_text())
    runs = summary["runs"]
    for name in ("unlimited", "limited"):
        arrays, meta = load_log(folder / f"{name}.npz")
        goal = np.array(meta["goal"])
        assert np.linalg.norm(arrays["ee_pos"][-1, : goal.size] - goal) < 2e-3
        assert runs[name]["arrival_time"] is not None
        assert runs[name]["quasi_static_force"] < QUASI_STATIC
    # The limit alone (obstacle-free rehearsals) slows the EE; with the scaled task the same
    # holds with the forearm. With rows each run meets its own forearm, so only the former.
    free = summary["free_arrival"]
    assert free["limited"] > free["unlimited"]
    if summary["route"] == "scaled":
        assert runs["limited"]["arrival_time"] > runs["unlimited"]["arrival_time"]


def test_the_printed_table_carries_the_summary(planar_run):
    folder, out = planar_run
    runs = json.loads((folder / "summary.json").read_text())["runs"]
    assert f"{runs['unlimited']['peak_force']:.1f}" in out
    assert f"{runs['limited']['peak_force']:.1f}" in out
    assert "≤ 320 (transient)" in out and "≤ 160 (quasi-static)" in out


def test_an_unsupported_robot_is_a_clear_error(tmp_path, capsys):
    code = main(
        ["reproduce", "iso15066", "--robot", "ur5", "--out", str(tmp_path), "--no-progress"]
    )
    assert code == 2
    assert "iso15066" in capsys.readouterr().err


def test_each_method_takes_its_route_and_the_qp_route_never_falls_back_to_kkt(planar_run):
    """A QP method holds the limits as rows, a closed form scales the task; on the rows route
    every tick's command is the QP's exact minimiser (or, where the QP is infeasible, the
    lexicographic solve): never the scaled kkt fallback, whatever the load."""
    folder, _ = planar_run
    summary = json.loads((folder / "summary.json").read_text())
    qp = summary["method"] in ("osqp", "proxsuite")
    assert summary["route"] == ("rows" if qp else "scaled")
    if not qp:
        return
    for name in ("unlimited", "limited"):
        arrays, _ = load_log(folder / f"{name}.npz")
        assert not np.any(arrays["solver_method"] == "kkt"), name
    assert summary["runs"]["limited"]["kkt_ticks"] == 0
