"""Smoke test of ``wbc bench``: the schedule, the JSON schema and the accuracy figures.

No timing is asserted (the machine is shared); what is asserted could fail: the interleaving
and statistics of the harness, the schema of the result, and that every method meets the
equivalence tolerances of docs/equivalences.md on the planar arm, whose minimiser is unique.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from wbc.bench.harness import QUICK, TimingConfig, Variant, run_interleaved, timing_stats
from wbc.cli import main
from wbc.compiled import core_available

#: Equivalence tolerances (docs/equivalences.md): contact residual of exact forms and of QPs,
#: gap to kkt.
EXACT_RESIDUAL = 1e-10
QP_RESIDUAL = 1e-6
GAP_TO_KKT = 1e-5


def test_run_interleaved_runs_every_tick_once_per_round_in_rotated_chunks() -> None:
    calls: list[tuple[str, int]] = []
    config = TimingConfig(ticks=10, chunk=4, rounds=2, warmup=3)
    variants = [Variant(name, lambda k, name=name: calls.append((name, k))) for name in "abc"]
    run_interleaved(variants, config)
    warmup, timed = calls[: 3 * 3], calls[3 * 3 :]
    # Warm-up: the last ticks of the periodic trajectory, untimed, once per variant.
    assert warmup == [(v, k) for v in "abc" for k in (7, 8, 9)]
    assert len(timed) == 2 * 3 * 10
    for round_calls in (timed[:30], timed[30:]):
        for name in "abc":
            assert [k for v, k in round_calls if v == name] == list(range(10))
    # Chunk order rotates: chunk c of round r starts with variant (c + r) mod 3.
    first_of_chunk = [timed[0][0], timed[4 * 3][0], timed[8 * 3][0], timed[30][0]]
    assert first_of_chunk == ["a", "b", "c", "b"]
    for variant in variants:
        assert [s.shape for s in variant.samples_ns] == [(10,), (10,)]
        assert all(np.all(s >= 0) for s in variant.samples_ns)


def test_timing_stats_pools_rounds_and_reports_their_spread() -> None:
    rounds = [np.arange(1, 101) * 1000, np.arange(101, 201) * 1000]  # ns
    stats = timing_stats(rounds)
    assert stats["median_us"] == pytest.approx(100.5)
    assert stats["p99_us"] == pytest.approx(np.percentile(np.arange(1, 201), 99))
    assert stats["rounds"]["medians_us"] == pytest.approx([50.5, 150.5])
    assert (stats["rounds"]["min_us"], stats["rounds"]["max_us"]) == pytest.approx((50.5, 150.5))
    assert stats["ticks"] == 200


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("bench")
    json_path, md_path = out / "bench.json", out / "bench.md"
    argv = ["bench", "--quick", "--robots", "planar4", "--json", str(json_path)]
    assert main([*argv, "--markdown", str(md_path)]) == 0
    return json.loads(json_path.read_text()), md_path.read_text()


def test_quick_json_has_machine_versions_and_schedule(quick_run: tuple[dict, str]) -> None:
    results, _ = quick_run
    machine, versions = results["machine"], results["versions"]
    assert machine["cpu"] and machine["cores"] >= 1
    assert versions["numpy"] == np.__version__
    for library in ("pinocchio", "osqp", "proxsuite", "qpsolvers", "pink"):
        assert versions[library], library
    assert results["timing"] == {
        "ticks": QUICK.ticks,
        "chunk": QUICK.chunk,
        "rounds": QUICK.rounds,
        "warmup": QUICK.warmup,
    }
    assert list(results["robots"]) == ["planar4"]


def test_quick_rows_have_the_schema_and_consistent_statistics(quick_run: tuple[dict, str]) -> None:
    results, markdown = quick_run
    robot = results["robots"]["planar4"]
    assert robot["dof"] == 4 and robot["unique_minimiser"] is True
    rows = robot["rows"]
    assert {"paper", "kkt", "osqp", "proxsuite", "qpsolvers:osqp"} <= set(rows["solve"])
    # One tick row per method, and per method on the compiled backend where it is built.
    compiled = {f"{m}, compiled" for m in rows["solve"]} if core_available() else set()
    assert set(rows["tick"]) == set(rows["solve"]) | compiled
    assert rows["peer"], "pink is installed: its peer rows must be there"
    assert set(rows["parts"]) >= {
        "pinocchio kinematics",
        "SafetyProblem(contacts=...)",
        "SafetyProblem(...) validating (not in the tick)",
        "kkt solve",
    }
    for group in ("solve", "tick", "peer", "parts"):
        for method, row in rows[group].items():
            rounds = row["rounds"]
            assert row["ticks"] == QUICK.ticks * QUICK.rounds, method
            assert len(rounds["medians_us"]) == QUICK.rounds
            # The pooled median of equal-size rounds lies between the round medians (up to the
            # last bit: both are ns / 1000 computed along different paths).
            slack = 1e-9 * rounds["max_us"]
            assert 0 < rounds["min_us"] - slack <= row["median_us"], method
            assert row["median_us"] <= rounds["max_us"] + slack, method
            assert row["median_us"] <= row["p99_us"], method
            assert f"`{method}`" in markdown
    simple = {k: r for k, r in rows["peer"].items() if k.startswith("pink:")}
    alike = {k: r for k, r in rows["peer"].items() if k.startswith("pink+contact:")}
    assert simple and alike and len(simple) + len(alike) == len(rows["peer"])
    for row in simple.values():
        assert row["contact_residual"] is None and "simpler job" in row["job"]
    for name, row in alike.items():  # like for like: the contact met, the kkt minimiser found
        assert "like for like" in row["job"]
        assert row["contact_residual"] <= QP_RESIDUAL, name
        # Active-set backends are exact; ProxQP runs at qpsolvers' default tolerances (pink
        # passes none), which leave ~4e-5 here.
        assert row["rel_gap_to_kkt"] <= (1e-3 if name.endswith(":proxqp") else GAP_TO_KKT), name
    fastest_pink = min(row["median_us"] for row in simple.values())
    fastest_alike = min(row["median_us"] for row in alike.values())
    for group in ("solve", "tick"):
        for row in rows[group].values():
            assert row["speedup_vs_pink"] == pytest.approx(fastest_pink / row["median_us"])
            assert row["speedup_vs_pink_contact"] == pytest.approx(fastest_alike / row["median_us"])


@pytest.mark.parametrize("group", ["solve", "tick"])
def test_every_method_meets_the_equivalence_tolerances(
    quick_run: tuple[dict, str], group: str
) -> None:
    rows = quick_run[0]["robots"]["planar4"]["rows"][group]
    for method, row in rows.items():
        limit = EXACT_RESIDUAL if method == "kkt" else QP_RESIDUAL
        assert row["contact_residual"] <= limit, (method, row["contact_residual"])
        assert row["rel_gap_to_kkt"] <= GAP_TO_KKT, (method, row["rel_gap_to_kkt"])
        assert set(row["statuses"]) == {"solved"}, (method, row["statuses"])
    assert rows["kkt"]["rel_gap_to_kkt"] == 0.0
