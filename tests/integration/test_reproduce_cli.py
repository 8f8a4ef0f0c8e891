"""``wbc reproduce``: files, summary and the printed paper-vs-ours table."""

import json

import numpy as np
import pytest

from wbc.cli import main
from wbc.simulation import REQUIRED_KEYS, load_log


def test_reproduce_collision_writes_logs_plot_summary_and_table(tmp_path, capsys):
    code = main(
        [
            "reproduce",
            "collision",
            "--forearm",
            "paper-fit",
            "--out",
            str(tmp_path),
            "--quick",
            "--no-progress",
        ]
    )
    assert code == 0
    folder = tmp_path / "collision"
    for name in ("no_reaction", "reaction_1", "reaction_2"):
        arrays, meta = load_log(folder / f"{name}.npz")
        assert set(REQUIRED_KEYS) <= set(arrays)
        assert meta["run"] == name and meta["robot"] == "planar4"
        assert meta["obstacles"][0]["capsule"]["radius"] == pytest.approx(0.04)
        assert arrays["t"][-1] - meta["impact_time_planned"] >= 2.0 - 1e-9
        assert meta["forearm"]["name"] == "paper-fit" and meta["forearm"]["fitted"]
    png = (folder / "fig6_collision_force.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((folder / "summary.json").read_text())
    peak = summary["runs"]["no_reaction"]["peak_force"]
    out = capsys.readouterr().out
    assert "67.78" in out and f"{peak:.2f}" in out  # the paper's number beside ours
    assert np.isclose(peak, 67.78, rtol=0.02)
    # The fitted forearm's rows say so, every one of them.
    rows = [line for line in out.splitlines() if line.startswith("| [planar4")]
    assert rows and all("fitted to the paper's 67.78 N" in row for row in rows)


def test_unknown_scenario_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "nonsense"])
    assert exc.value.code == 2


def test_collision_on_an_arm_without_a_setup_is_a_clear_error(tmp_path, capsys):
    code = main(
        ["reproduce", "collision", "--robot", "ur5", "--out", str(tmp_path), "--no-progress"]
    )
    assert code == 2
    assert "planar4" in capsys.readouterr().err


def test_view_flag_hands_the_run_folder_to_the_viewer(tmp_path, monkeypatch):
    import wbc.viz

    seen = []
    monkeypatch.setattr(wbc.viz, "view_run", lambda path, **kw: seen.append(path) or 0)
    code = main(
        ["reproduce", "autonomous", "--out", str(tmp_path), "--quick", "--no-progress", "--view"]
    )
    assert code == 0
    assert seen == [tmp_path / "autonomous"]
    assert list(seen[0].glob("*.npz"))  # the viewer is given a folder that holds the logs


def test_all_skips_scenarios_that_do_not_run_on_the_robot(tmp_path, monkeypatch, capsys):
    """`all --robot R` runs what R can and names what it skipped; a lone scenario still fails."""
    import wbc.scenarios
    from wbc.errors import UnsupportedRobotError
    from wbc.scenarios import ScenarioResult, TableRow

    def planar_only(out_dir, robot_name, **_):
        raise UnsupportedRobotError(f"planar_only runs on planar4, not {robot_name!r}")

    def anywhere(out_dir, robot_name, **_):
        return ScenarioResult("anywhere", {}, (TableRow("robot", "—", robot_name),), ())

    fakes = {"planar_only": planar_only, "anywhere": anywhere}
    monkeypatch.setattr(wbc.scenarios, "SCENARIOS", dict.fromkeys(fakes, "unused"))
    monkeypatch.setattr(wbc.scenarios, "get_scenario", fakes.__getitem__)
    args = ["reproduce", "all", "--robot", "panda", "--out", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "planar_only: skipped (planar_only runs on planar4, not 'panda')" in captured.err
    assert "panda" in captured.out  # the other scenario ran, on the Panda
    # Every scenario skipped is an error, and so is one asked for by name.
    monkeypatch.setattr(wbc.scenarios, "SCENARIOS", {"planar_only": "unused"})
    assert main(args) == 2
    assert "no scenario runs on --robot panda" in capsys.readouterr().err


def test_a_planar_only_scenario_on_the_panda_is_an_unsupported_robot_error(tmp_path):
    from wbc.errors import RobotModelError, UnsupportedRobotError
    from wbc.scenarios import get_scenario

    for name in ("cooperative", "unified", "contact1d", "robustness"):
        with pytest.raises(UnsupportedRobotError, match="planar4") as err:
            get_scenario(name)(tmp_path / name, robot_name="panda", quick=True, progress=False)
        assert isinstance(err.value, RobotModelError | ValueError)
