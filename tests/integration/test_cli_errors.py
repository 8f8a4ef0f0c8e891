"""Bad ``wbc`` invocations: one line on stderr, exit code 2, nothing written — and fast, since
every path and option is checked before any simulation or timing starts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from wbc.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _fails_with_one_line(capsys, argv: list[str], *needles: str) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1, err
    assert lines[0].startswith("wbc"), lines[0]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    path = tmp_path / "plain.txt"
    path.write_text("not a folder\n")
    return path


def test_reproduce_out_under_a_file(capsys, a_file: Path):
    _fails_with_one_line(
        capsys,
        ["reproduce", "collision", "--quick", "--no-progress", "--out", str(a_file / "results")],
        "--out",
        "not a folder",
    )
    assert a_file.read_text() == "not a folder\n"


def test_reproduce_out_is_a_file(capsys, a_file: Path):
    _fails_with_one_line(
        capsys, ["reproduce", "collision", "--out", str(a_file)], "is a file, not a folder"
    )


def test_reproduce_out_where_nothing_can_be_written(capsys):
    _fails_with_one_line(
        capsys, ["reproduce", "collision", "--out", "/proc/wbc-results"], "cannot write in /proc"
    )


def test_reproduce_config_errors_name_the_file_and_field(capsys, tmp_path: Path):
    bad = tmp_path / "gains.toml"
    bad.write_text('contact_damping = "high"\n')
    out = tmp_path / "out"
    _fails_with_one_line(
        capsys,
        ["reproduce", "collision", "--config", str(bad), "--out", str(out)],
        "gains.toml",
        "contact_damping must be a number",
    )
    _fails_with_one_line(
        capsys,
        ["reproduce", "collision", "--config", str(tmp_path / "missing.toml"), "--out", str(out)],
        "missing.toml not found",
    )
    assert not out.exists()


def test_an_os_error_during_a_run_is_one_line(capsys, tmp_path: Path, monkeypatch):
    import wbc.scenarios

    def scenario(out_dir, **kwargs):
        raise PermissionError(13, "Permission denied", str(out_dir / "summary.json"))

    monkeypatch.setattr(wbc.scenarios, "get_scenario", lambda name: scenario)
    line = _fails_with_one_line(
        capsys,
        ["reproduce", "collision", "--out", str(tmp_path)],
        "summary.json",
        "Permission denied",
    )
    assert "Traceback" not in line


def test_bench_unknown_method_and_robot_list_the_choices(capsys):
    _fails_with_one_line(
        capsys, ["bench", "--methods", "foo"], "invalid choice: 'foo'", "kkt", "qpsolvers:daqp"
    )
    _fails_with_one_line(
        capsys, ["bench", "--robots", "r2d2"], "invalid choice: 'r2d2'", "planar4", "talos"
    )


@pytest.mark.parametrize(
    ("flag", "name", "needle"),
    [
        ("--json", "under/../plain.txt/x.json", "not a folder"),
        ("--json", "results.txt", "must end in .json"),
        ("--markdown", "report.json", "must end in .md"),
        ("--plot", ".", "must end in .png"),
    ],
)
def test_bench_output_paths_are_checked_before_timing(capsys, a_file: Path, flag, name, needle):
    path = a_file.parent / name.replace("plain.txt", a_file.name)
    line = _fails_with_one_line(
        capsys, ["bench", "--quick", "--robots", "planar4", flag, str(path)], flag, needle
    )
    assert "rows ×" not in capsys.readouterr().err  # nothing was timed
    assert line


def test_bench_rejects_zero_ticks(capsys):
    _fails_with_one_line(capsys, ["bench", "--ticks", "0"], "--ticks must be ≥ 1")


def test_view_a_file_that_is_not_a_run_log(capsys, a_file: Path, tmp_path: Path):
    _fails_with_one_line(capsys, ["view", str(a_file), "--no-open"], "is not a run log")
    fake = tmp_path / "fake.npz"
    fake.write_bytes(b"\x80\x04 pickled?")
    _fails_with_one_line(capsys, ["view", str(fake), "--no-open"], "is not a run log (.npz)")
    fake.write_bytes(b"PK\x03\x04 not really a zip")
    _fails_with_one_line(capsys, ["view", str(fake), "--no-open"], "is not a run log (.npz)")


def test_unknown_scenario_is_one_line(capsys):
    _fails_with_one_line(capsys, ["reproduce", "nonsense"], "invalid choice: 'nonsense'")


def test_help_is_plain_text():
    for command in ("reproduce", "bench", "view"):
        result = subprocess.run(
            [sys.executable, "-m", "wbc.cli", command, "--help"],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        )
        assert result.returncode == 0, result.stderr
        assert "``" not in result.stdout and ":func:" not in result.stdout, result.stdout
    assert "planar4" in result.stdout or command != "bench"
