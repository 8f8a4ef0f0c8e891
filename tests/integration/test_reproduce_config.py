"""``wbc reproduce --config``: the file is the base config; logs and summary record it all."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import wbc
from wbc.cli import main
from wbc.controller.config import ControllerConfig
from wbc.scenarios import SCENARIOS, get_scenario
from wbc.scenarios.provenance import drain_runs, record_run
from wbc.simulation import load_log


def _stray_run(name: str) -> dict:
    """A run simulated outside any reproduce (as a test or a script does): its meta."""
    meta = {"run": name}
    record_run(meta, SimpleNamespace(config=ControllerConfig(v_max=0.1)))
    return meta


def test_config_file_reaches_the_runs_and_everything_is_recorded(tmp_path: Path, capsys):
    config = tmp_path / "gains.toml"
    # v_max is not set by the collision scenario: the file's value is used; contact_damping
    # is what each run studies: the scenario's value wins and the command says so.
    config.write_text("v_max = 0.2\ncontact_damping = 123.0\n\n[cooperative]\nmin_damping = 7.0\n")
    out = tmp_path / "out"
    # A collision run simulated earlier in the same process, outside any reproduce (the
    # scenario tests do this): it must not reach this command's summary.
    _stray_run("no_reaction")
    code = main(
        [
            "reproduce",
            "collision",
            "--quick",
            "--no-progress",
            "--config",
            str(config),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    err = capsys.readouterr().err
    assert "contact_damping" in err and "not used" in err
    summary = json.loads((out / "collision" / "summary.json").read_text())
    provenance = summary["provenance"]
    assert provenance["versions"]["wbc"] == wbc.__version__
    assert provenance["versions"]["pinocchio"]
    assert {"no_reaction", "reaction_1", "reaction_2"} <= set(provenance["configs"])
    for name in ("no_reaction", "reaction_1", "reaction_2"):
        recorded = provenance["configs"][name]
        _, meta = load_log(out / "collision" / f"{name}.npz")
        assert meta["config"] == recorded and meta["versions"]["wbc"] == wbc.__version__
        restored = ControllerConfig.from_dict(recorded)  # the full config, loadable as it is
        assert restored.v_max == 0.2 and restored.cooperative.min_damping == 7.0
    assert ControllerConfig.from_dict(provenance["configs"]["reaction_1"]).contact_damping == 50.0


def test_a_run_outside_a_reproduce_is_in_its_own_log_only():
    meta = _stray_run("reaction_1")
    assert meta["config"]["v_max"] == 0.1 and meta["versions"]["wbc"] == wbc.__version__
    assert drain_runs()["configs"] == {}  # nothing kept for a later summary


def test_every_scenario_collects_its_own_runs():
    from wbc.scenarios.provenance import collects_runs

    unscoped = [name for name in SCENARIOS if not hasattr(get_scenario(name), "__wrapped__")]
    assert unscoped == [], "these reproduce functions lack @collects_runs"

    @collects_runs
    def reproduce():
        _stray_run("inside")
        return drain_runs()

    assert list(reproduce()["configs"]) == ["inside"]
    assert drain_runs()["configs"] == {}  # the scope ended with the call
