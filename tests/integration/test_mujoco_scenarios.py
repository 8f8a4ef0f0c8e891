"""The scenarios on the MuJoCo plant beside our own: the reaction helps there too, and the
printed tables name their plant and agree (closed loop; the plant itself is unit-tested in
tests/unit/simulation/test_mujoco_plant.py)."""

import re

import pytest

from wbc.cli import main
from wbc.scenarios import collision

pytest.importorskip("mujoco")


def _fitted_peaks(robot, plant: str, reaction: str, after_impact: float) -> dict[str, float]:
    """The peak contact force of the no-reaction run and of ``reaction``, fitted forearm."""
    setup = collision.collision_setup(robot, plant=plant)
    assert setup.impact_time > 0.05  # the forearm is placed ahead, not on the arm
    index = {"reaction_1": 0, "reaction_2": 1}[reaction]
    peaks = {}
    for name, react, (m_c, c_c) in (
        ("no_reaction", False, (1.0, 100.0)),
        (reaction, True, collision.REACTION_SETS[index]),
    ):
        log = collision.simulate_run(
            robot,
            setup,
            name,
            react,
            m_c,
            c_c,
            after_impact=after_impact,
            plant_kind=plant,
            forearm="paper-fit",
        )
        if robot.name == "panda":
            assert log.meta["link_shape"] == "fitted"
        peaks[name] = collision.run_metrics(log.arrays())["peak_force"]
    return peaks


def test_reaction_lowers_the_peak_in_mujoco(planar4):
    peaks = _fitted_peaks(planar4, "mujoco", "reaction_1", after_impact=0.12)
    # The fitted surface gives the paper's unreacted peak, and reacting takes off over half.
    assert peaks["no_reaction"] == pytest.approx(collision.PAPER_PEAK_NO_REACTION, rel=0.03)
    assert peaks["reaction_1"] < 0.5 * peaks["no_reaction"]
    assert peaks["reaction_1"] < collision.PAIN_THRESHOLD


def _table(out: str) -> list[list[str]]:
    rows = [line for line in out.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in re.split(r"\s\|\s", row.strip("| "))] for row in rows]


def _tables_on_both_plants(scenario: str, tmp_path, capsys) -> dict[str, list[list[str]]]:
    """``wbc reproduce SCENARIO --quick`` on each plant: the table it printed, by plant."""
    tables = {}
    for kind in ("pinocchio", "mujoco"):
        args = ["reproduce", scenario, "--plant", kind, "--quick", "--no-progress"]
        assert main([*args, "--out", str(tmp_path / kind)]) == 0
        tables[kind] = _table(capsys.readouterr().out)
    return tables


def test_reproduce_collision_prints_the_same_table_on_both_plants(tmp_path, capsys):
    tables = _tables_on_both_plants("collision", tmp_path, capsys)
    # Every row names its plant: "[planar4, mujoco, iso] ..."; the rest is the same.
    quantities = {
        k: [row[0].replace(f", {k}, ", ", PLANT, ") for row in t] for k, t in tables.items()
    }
    assert quantities["pinocchio"] == quantities["mujoco"]
    assert all("PLANT" in q for q in quantities["mujoco"][1:])
    assert len(quantities["mujoco"]) == 18  # header + 17 rows (bound, re-strike, clip, saturation)
    import json

    summary = json.loads((tmp_path / "mujoco" / "collision" / "summary.json").read_text())
    assert summary["plant"] == "mujoco"


@pytest.mark.parametrize("kind", ["pinocchio", "mujoco"])
def test_panda_collision_reaction_lowers_the_peak_in_both_plants(kind):
    peaks = _fitted_peaks(collision.load_arm("panda"), kind, "reaction_2", after_impact=0.1)
    assert peaks["no_reaction"] > 40.0  # a real strike under gravity, on fitted capsules
    assert peaks["reaction_2"] < 0.5 * peaks["no_reaction"]


def test_contact_free_scenarios_print_the_same_table_on_both_plants(tmp_path, capsys):
    """``resume`` holds the EE by a spring (the EE-force path) and never touches an obstacle:
    both plants must print the very same numbers."""
    tables = _tables_on_both_plants("resume", tmp_path, capsys)
    # Every column but the set-up, which names the plant.
    same = {kind: [row[:4] for row in rows] for kind, rows in tables.items()}
    assert same["pinocchio"] == same["mujoco"]
