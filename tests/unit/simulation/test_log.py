"""Run log: round trip through .npz, required keys, consistent rows."""

import numpy as np
import pytest

from wbc.simulation import REQUIRED_KEYS, RunLog, load_log


def _row(k: int) -> dict:
    n = 4
    return dict(
        t=k * 1e-3,
        q=np.full(n, k),
        qdot=np.zeros(n),
        qdot_cmd=np.zeros(n),
        ee_pos=np.array([k, 0.0, 0.0]),
        ee_vel=np.zeros(3),
        contact_force=np.zeros(3),
        contact_force_peak=0.0,
        mode=1,
        contact_active=False,
        tau=np.zeros(n),
        tau_saturated=np.zeros(n, dtype=bool),
    )


def test_round_trip_keeps_arrays_and_meta(tmp_path):
    log = RunLog({"robot": "planar4", "run": "x", "obstacles": [{"radius": 0.04}]})
    for k in range(5):
        log.append(**_row(k))
    path = log.save(tmp_path / "run.npz")
    arrays, meta = load_log(path)
    assert set(REQUIRED_KEYS) <= set(arrays)
    assert arrays["q"].shape == (5, 4) and arrays["ee_pos"][3, 0] == 3.0
    assert arrays["tau_saturated"].dtype == bool
    assert meta == {"robot": "planar4", "run": "x", "obstacles": [{"radius": 0.04}]}


def test_missing_required_key_is_refused(tmp_path):
    log = RunLog({})
    row = _row(0)
    del row["tau"]
    log.append(**row)
    with pytest.raises(ValueError, match="tau"):
        log.save(tmp_path / "bad.npz")


def test_rows_must_share_keys():
    log = RunLog({})
    log.append(**_row(0))
    with pytest.raises(ValueError):
        log.append(**(_row(1) | {"extra": 1.0}))


def test_one_reader_for_every_log_consumer(tmp_path):
    """Simulation and viewer read logs through one routine, with the same clear errors."""
    from wbc.viz.runlog import load_replay

    bad = tmp_path / "notes.npz"
    bad.write_text("not a numpy archive")
    for reader in (load_log, load_replay):
        with pytest.raises(ValueError, match="not a run log"):
            reader(bad)
        with pytest.raises(ValueError, match="run log not found"):
            reader(tmp_path / "missing.npz")
