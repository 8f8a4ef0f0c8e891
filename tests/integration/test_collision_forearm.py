"""The collision with the predicted forearm (ISO/TS 15066): claims that could fail.

Nothing here is fitted: the forearm is ISO's 2 kg behind a 40 N/mm spring. The 1-D two-mass
bound ``v √(k μ)`` predicts the unreacted peak; the reaction must come in under it, the
runs must say when the servo saturated, Fig. 7 must follow the paper's trend wherever it
did not, and no later contact may be harder than the first.
"""

import numpy as np
import pytest

from wbc.safety.effective_mass import reduced_mass
from wbc.scenarios import collision, collision_report, sweep
from wbc.scenarios.forearm import FOREARMS, ISO, PAPER_FIT, forearm_named
from wbc.simulation import PlantConfig

PLANTS = ["pinocchio", "mujoco"]


@pytest.fixture(scope="module", params=PLANTS)
def iso_runs(request, planar4):
    plant = request.param
    setup = collision.collision_setup(planar4, plant=plant)
    runs = {"no_reaction": (False, 1.0, 100.0)} | {
        f"reaction_{i}": (True, m_c, c_c)
        for i, (m_c, c_c) in enumerate(collision.REACTION_SETS, start=1)
    }
    metrics, arrays = {}, {}
    for name, (react, m_c, c_c) in runs.items():
        log = collision.simulate_run(planar4, setup, name, react, m_c, c_c, plant_kind=plant)
        assert log.meta["forearm"]["name"] == "iso"
        arrays[name] = log.arrays()
        metrics[name] = collision.run_metrics(arrays[name], planar4)
    return plant, setup, metrics, arrays


def test_the_default_forearm_is_predicted_and_the_fitted_one_is_named():
    assert forearm_named("iso") is ISO and set(FOREARMS) == {"iso", "paper-fit"}
    assert ISO.mass == 2.0 and ISO.surface.stiffness == 40e3  # ISO/TS 15066: 2 kg, 40 N/mm
    assert ISO.surface.exponent == 1.0 and ISO.surface.alpha == 0.0  # a linear spring
    assert not ISO.fitted and PAPER_FIT.fitted
    assert "fitted to the paper's 67.78 N" in PAPER_FIT.label
    with pytest.raises(ValueError, match="unknown forearm"):
        forearm_named("soft")


def test_no_reaction_peak_is_the_1d_bound(iso_runs):
    """Predicted, not fitted: the unreacted peak lies within 5 % of v √(k μ) on both plants
    (182.0 N on ours, 179.9 N on MuJoCo's sprung skin, against 175.7 N; MuJoCo's soft
    constraint at impedance 0.99 gave 216.1 N, 23 % over, before the skin)."""
    plant, setup, metrics, _ = iso_runs
    bound = collision.ideal_peak(setup)
    assert 100.0 < bound < 300.0
    assert metrics["no_reaction"]["peak_force"] == pytest.approx(bound, rel=0.05), plant
    assert np.isnan(collision.ideal_peak(setup, "paper-fit"))  # Hunt–Crossley: no single k


@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_reaction_peak_is_below_the_no_reaction_peak(iso_runs, run):
    plant, _, metrics, _ = iso_runs
    assert metrics[run]["peak_force"] < 0.95 * metrics["no_reaction"]["peak_force"], plant


@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_no_later_contact_is_harder_than_the_first(iso_runs, run):
    plant, _, metrics, _ = iso_runs
    r = metrics[run]
    assert r["logged_after_impact"] >= 2.0 - 1e-9
    assert r["first_contact_end"] < r["impact_time"] + 0.1
    assert r["restrike_force"] < r["first_peak_force"], plant


@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_no_restrike_with_the_predicted_forearm(iso_runs, run):
    plant, _, metrics, _ = iso_runs
    r = metrics[run]
    assert r["restrike_force"] <= r["restrike_limit"], f"{plant}: {r['restrike_force']:.1f} N"


def test_impact_saturation_is_counted_in_the_window(iso_runs):
    _, _, metrics, arrays = iso_runs
    for name, m in metrics.items():
        sat = arrays[name]["tau_saturated"].any(axis=1)
        assert 0 <= m["impact_saturated_ticks"] <= min(m["servo_saturated_ticks"], sat.sum())
        assert m["impact_saturated_ticks"] <= round(collision.IMPACT_WINDOW / 1e-3) + 1


def test_the_printed_table_says_who_claims_what_and_flags_saturation(iso_runs, planar4):
    """Every row names its robot, plant and forearm; the ``paper`` column holds only the
    paper's words or numbers (no project bound); a saturated impact says so, with the
    ticks by the peak."""
    plant, setup, metrics, _ = iso_runs
    rows = collision_report.table(metrics, planar4, setup, ISO, plant, "1 N for 50 ms")
    paper_words = {
        "—",
        f"{collision.IMPACT_SPEED}",
        collision_report.PAPER_NO_REACTION,
        collision_report.PAPER_REMAINING,
        collision_report.PAPER_REACTION,
        collision_report.PAPER_RELEASE,
    }
    for row in rows:
        assert row.quantity.startswith(f"[planar4, {plant}, iso] "), row.quantity
        assert row.paper in paper_words, row.paper
        assert not any(bound in row.paper for bound in ("<", "≤", "≥")), row.paper
    for name in ("reaction_1", "reaction_2"):
        m = metrics[name]
        (peak_row,) = [
            r
            for r in rows
            if r.quantity.endswith(": peak force (N)") and f"reaction {name[-1]} (" in r.quantity
        ]
        flagged = "servo saturated" in peak_row.ours
        assert flagged == (m["impact_saturated_ticks"] > 0), (plant, name, peak_row.ours)
        if flagged:
            assert f"{m['peak_saturated_ticks']} by the peak" in peak_row.ours


def test_monotonicity_check_finds_a_break_outside_saturation_only():
    peak = np.array([[10.0, 8.0], [12.0, 13.0]])  # row 1: higher C_c gives a *higher* peak
    free = np.zeros((2, 2), dtype=int)
    assert sweep.monotonicity_violations(peak, free) == ["C_c column 0->1 at M_c row 1"]
    saturated = free.copy()
    saturated[1, 1] = 3
    assert sweep.monotonicity_violations(peak, saturated) == []
    peak[1, 0] = 5.0  # heavier M_c with a lower peak
    assert "M_c row 0->1 at C_c column 0" in sweep.monotonicity_violations(peak, free)


def test_saturation_by_the_peak_counts_only_what_came_before_it(iso_runs):
    """A joint at its torque limit after the peak cannot have shaped it: it is not counted
    by the peak, and moving such ticks earlier makes them count."""
    plant, _, metrics, arrays = iso_runs
    for name, m in metrics.items():
        sat = arrays[name]["tau_saturated"].any(axis=1)
        k = int(np.flatnonzero(arrays[name]["t"] == m["peak_time"])[0])
        assert m["peak_saturated_ticks"] == int(sat[: k + 1].sum()), (plant, name)
        assert m["peak_saturated_ticks"] <= m["servo_saturated_ticks"]
    # Synthetic: saturation only after the peak, then only before it.
    run = {key: value.copy() for key, value in arrays["reaction_1"].items()}
    k = int(np.flatnonzero(run["t"] == metrics["reaction_1"]["peak_time"])[0])
    run["tau_saturated"][:] = False
    run["tau_saturated"][k + 1 : k + 6, 0] = True
    after = collision.run_metrics(run)
    assert after["peak_saturated_ticks"] == 0 and after["servo_saturated_ticks"] == 5
    run["tau_saturated"][:] = False
    run["tau_saturated"][k - 4 : k + 1, 1] = True
    assert collision.run_metrics(run)["peak_saturated_ticks"] == 5


@pytest.mark.parametrize("plant", PLANTS)
def test_fig7_follows_the_trend_outside_saturation_with_the_predicted_forearm(planar4, plant):
    """The paper's trend on the cells whose peak came before any torque saturation, on both
    plants (on MuJoCo every cell saturates somewhere in the run, mostly after the peak),
    and no cell above the 1-D bound."""
    grid = sweep.sweep(planar4, (0.5, 2.0, 8.0), (25.0, 100.0, 400.0), progress=False, plant=plant)
    peak, sat = grid["peak"], grid["peak_saturated_ticks"]
    assert np.all(sat <= grid["saturated_ticks"])
    assert sweep.monotonicity_violations(peak, sat) == [], plant
    assert (sat == 0).sum() >= 4, plant  # enough cells outside saturation to check
    assert peak.max() < float(grid["ideal_peak"])  # no cell above the 1-D bound


def test_peaks_rise_with_tissue_stiffness(planar4):
    setup = collision.collision_setup(planar4)
    s = collision_report.sensitivity(planar4, setup, ISO, "kkt", "pinocchio")
    for name, peaks in s["peak_by_stiffness"].items():
        assert np.all(np.diff(peaks) > 0.0), name
    assert len(s["peak_by_hold"]["no_reaction"]) == len(collision_report.HOLD_STIFFNESSES)


@pytest.mark.parametrize("plant", PLANTS)
def test_the_contact_force_does_not_answer_the_servo_within_one_tick(planar4, plant):
    """The forearm's force is a spring's on both plants, whatever pushes it (docs/collision.md,
    "The MuJoCo tissue").

    Two reactions whose commands first differ in the same tick, from the same state: a
    contact that cancelled the contact point's unconstrained acceleration (a rigid
    constraint, or MuJoCo's soft one at impedance 0.99, as this plant's forearm was before
    its sprung skin) would pass the servo's braking, ``μ K_v n·J Δq̇_cmd`` (17.5 N here),
    into the force within the tick; a spring's force follows the penetration only. Both
    plants: under a twentieth of that, and under 1 N (measured 0.31 N on ours, 0.37 N on
    MuJoCo, whose skin mass, 2 g, is what the servo's push meets).
    """
    setup = collision.collision_setup(planar4, plant=plant)
    logs = [
        collision.simulate_run(
            planar4, setup, f"C{c_c:g}", True, 1.0, c_c, after_impact=0.005, plant_kind=plant
        ).arrays()
        for c_c in (200.0, 400.0)
    ]
    first = int(np.flatnonzero(logs[0]["contact_force_peak"] > 0.0)[0])
    k = first + 1  # the first tick whose commands differ
    for key in ("q", "qdot", "qdot_cmd"):
        np.testing.assert_array_equal(logs[0][key][:k], logs[1][key][:k])
    assert not np.allclose(logs[0]["qdot_cmd"][k], logs[1]["qdot_cmd"][k])
    J, _ = planar4.contact_jacobian(2, q=logs[0]["q"][first - 1])
    tip = (J @ logs[0]["qdot"][first - 1])[:2]
    normal = tip / np.linalg.norm(tip)
    command_gap = float(normal @ (J @ (logs[0]["qdot_cmd"][k] - logs[1]["qdot_cmd"][k]))[:2])
    mu = reduced_mass(ISO.mass, setup.effective_mass)
    servo_share = mu * PlantConfig().servo_gain * command_gap
    force_gap = float(logs[0]["contact_force_peak"][k] - logs[1]["contact_force_peak"][k])
    assert servo_share > 10.0  # the stiffer reaction brakes harder: a sizeable share
    assert abs(force_gap) < min(0.05 * servo_share, 1.0), (plant, force_gap, servo_share)
