"""The contact-case scenarios are `wbc reproduce` choices, in `all`, and refuse other robots."""

from __future__ import annotations

import pytest

from wbc.cli import build_parser, main
from wbc.scenarios import SCENARIOS, get_scenario


@pytest.mark.parametrize("name", ["contact1d", "panda-collision", "robustness"])
def test_scenario_is_a_choice(name):
    assert name in SCENARIOS
    assert callable(get_scenario(name))
    args = build_parser().parse_args(["reproduce", name, "--plant", "mujoco"])
    assert args.scenario == name and args.plant == "mujoco"


@pytest.mark.parametrize("name", ["contact1d", "robustness"])
def test_planar_scenarios_refuse_another_robot(name, tmp_path, capsys):
    code = main(["reproduce", name, "--robot", "panda", "--out", str(tmp_path), "--no-progress"])
    assert code == 2
    assert "planar4" in capsys.readouterr().err
