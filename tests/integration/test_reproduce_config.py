"""``wbc reproduce --config``: the file is the base config; logs and summary record it all."""

from __future__ import annotations

import json
from pathlib import Path

import wbc
from wbc.cli import main
from wbc.controller.config import ControllerConfig
from wbc.simulation import load_log


def test_config_file_reaches_the_runs_and_everything_is_recorded(tmp_path: Path, capsys):
    config = tmp_path / "gains.toml"
    # v_max is not set by the collision scenario: the file's value is used; contact_damping
    # is what each run studies: the scenario's value wins and the command says so.
    config.write_text("v_max = 0.2\ncontact_damping = 123.0\n\n[cooperative]\nmin_damping = 7.0\n")
    out = tmp_path / "out"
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
