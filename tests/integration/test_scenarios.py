"""The paper's experiments, reduced: each test asserts on the run logs (docs/conventions.md §6)."""

import numpy as np
import pytest

from wbc.scenarios import collision

# ---------------------------------------------------------------------------- collision


@pytest.fixture(scope="module")
def collision_runs(planar4):
    """The three runs as ``wbc reproduce collision`` makes them: the controller's default
    release rule, logs :data:`collision.AFTER_IMPACT` (2 s) past the impact."""
    setup = collision.collision_setup(planar4)
    fit = "paper-fit"  # these tests check the forearm fitted to the paper's 67.78 N
    runs = {
        "no_reaction": collision.simulate_run(planar4, setup, "no_reaction", False, forearm=fit)
    }
    for i, (m_c, c_c) in enumerate(collision.REACTION_SETS, start=1):
        runs[f"reaction_{i}"] = collision.simulate_run(
            planar4, setup, f"reaction_{i}", True, m_c, c_c, forearm=fit
        )
    arrays = {name: log.arrays() for name, log in runs.items()}
    return setup, arrays, {n: collision.run_metrics(a, planar4) for n, a in arrays.items()}


def test_forearm_is_hit_by_the_link2_tip_at_089(collision_runs):
    _, arrays, metrics = collision_runs
    assert metrics["no_reaction"]["impact_speed"] == pytest.approx(0.89, abs=0.02)
    first = np.flatnonzero(arrays["no_reaction"]["contact_force_peak"] > 0)[0]
    assert arrays["no_reaction"]["contact_link"][first] == collision.CONTACT_LINK


def test_calibrated_stiffness_gives_the_papers_peak_and_clamping(collision_runs):
    _, arrays, metrics = collision_runs
    nr = metrics["no_reaction"]
    assert nr["peak_force"] == pytest.approx(collision.PAPER_PEAK_NO_REACTION, rel=0.015)
    assert nr["peak_force"] > collision.PAIN_THRESHOLD
    # Clamping: 0.5 s after the impact the arm still pushes the forearm.
    assert nr["force_at_0_5s"] > 10.0
    assert not arrays["no_reaction"]["contact_active"].any()  # no reaction at all


def test_runs_use_the_default_release_rule_and_log_2s_past_the_impact(collision_runs):
    _, arrays, metrics = collision_runs
    assert collision.RELEASE_HOLD is None
    for name, m in metrics.items():
        assert m["logged_after_impact"] >= 2.0 - 1e-9, name


@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_reaction_stays_well_under_the_pain_threshold_and_releases(collision_runs, run):
    _, arrays, metrics = collision_runs
    r = metrics[run]
    assert r["peak_force"] < 0.6 * collision.PAIN_THRESHOLD
    assert r["released"] and r["time_to_release"] < 0.15
    assert arrays[run]["contact_active"].any()


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_no_restrike_after_the_first_contact_ends(collision_runs, planar4, plant, run):
    """After the first contact has ended (force under the release threshold for the
    release hold), no later force exceeds min(50 N, max(first peak, 10 N)): on both plants,
    with the default release rule (the MuJoCo twin of this test, formerly in
    test_mujoco_plant.py, merged here with its assertions)."""
    if plant == "pinocchio":
        _, arrays, metrics = collision_runs
        r, a = metrics[run], arrays[run]
    else:
        pytest.importorskip("mujoco")
        setup = collision.collision_setup(planar4, plant="mujoco")
        m_c, c_c = collision.REACTION_SETS[int(run[-1]) - 1]
        log = collision.simulate_run(
            planar4, setup, run, True, m_c, c_c, plant_kind="mujoco", forearm="paper-fit"
        )
        a = log.arrays()
        r = collision.run_metrics(a, planar4)
    assert r["logged_after_impact"] >= 2.0 - 1e-9
    end = r["first_contact_end"]
    assert end < r["impact_time"] + 1.0
    assert end < a["t"][-1] - 1.0  # ended, with more than a second of log after it
    later = a["contact_force_peak"][a["t"] >= end]
    limit = min(50.0, max(r["first_peak_force"], 10.0))
    assert later.max() <= limit, f"{run}: {later.max():.1f} N after {end:.3f} s > {limit:.1f}"
    assert r["restrike_force"] <= limit, f"{r['restrike_force']:.1f} N > {limit:.1f} N"
    assert not r["restrike"]


def test_lower_contact_mass_and_higher_damping_lower_the_peak(collision_runs):
    _, _, metrics = collision_runs
    assert metrics["reaction_2"]["peak_force"] < metrics["reaction_1"]["peak_force"]
    assert metrics["reaction_1"]["peak_force"] < metrics["no_reaction"]["peak_force"]


def test_collision_logs_carry_the_obstacle_for_viewers(collision_runs):
    setup, arrays, _ = collision_runs
    import json

    meta = json.loads(str(arrays["no_reaction"]["meta"]))
    capsule = meta["obstacles"][0]["capsule"]
    assert np.allclose(capsule["a"], setup.forearm.a)
    assert meta["scenario"] == "collision" and meta["run"] == "no_reaction"
    T = len(arrays["no_reaction"]["t"])
    assert arrays["no_reaction"]["contact_force"].shape == (T, 3)
    assert arrays["no_reaction"]["tau_saturated"].dtype == bool


# ---------------------------------------------------------------------------- sweep


def test_sweep_peak_falls_with_lower_mass_and_higher_damping_then_flattens(planar4):
    from wbc.scenarios import sweep

    grid = sweep.sweep(planar4, (0.25, 8.0), (10.0, 800.0), progress=False, forearm="paper-fit")
    peak, sat = grid["peak"], grid["saturated_ticks"]
    assert peak[1, 0] > peak[0, 0] + 10.0  # lower mass → lower peak
    assert peak[1, 0] > peak[1, 1] + 10.0  # higher damping → lower peak
    # Where the admittance is stiff the servo saturates and the trend stops.
    assert sat[0, 1] > 0 and sat[1, 0] == 0
    assert abs(peak[0, 0] - peak[0, 1]) < 0.2 * (peak[1, 0] - peak[1, 1])


# ---------------------------------------------------------------------------- autonomous


@pytest.fixture(scope="module")
def autonomous_run(planar4):
    from wbc.scenarios import autonomous

    log, goal = autonomous.simulate_motion(planar4, 2.6)
    start = goal - autonomous.STARTS["planar4"][1]
    return log.arrays(), goal, start


def test_autonomous_motion_is_synchronised_and_under_v_max(autonomous_run):
    from wbc.scenarios import autonomous

    arrays, goal, start = autonomous_run
    metrics = autonomous.motion_metrics(arrays, goal, start)
    assert metrics["peak_speed"] <= autonomous.V_MAX * 1.02
    assert metrics["arrival_spread"] < 0.05
    assert metrics["overshoot"] < 1e-3
    assert metrics["final_error"] < autonomous.ARRIVAL_TOLERANCE
    assert (arrays["mode"] == 1).all()
    # Limiting each axis on its own instead (no Eq. 15): axes arrive ~1 s apart, too fast.
    offset = goal - start
    xs, vs = autonomous.per_axis_limited(offset, 2.6)
    t = arrays["t"]
    spread = abs(
        autonomous.arrival_time(t, xs[:, 0] - offset[0])
        - autonomous.arrival_time(t, xs[:, 1] - offset[1])
    )
    assert spread > 0.5
    assert np.linalg.norm(vs, axis=1).max() > 1.2 * autonomous.V_MAX


def test_autonomous_profile_is_comparable_to_trapezoid_and_quintic(autonomous_run):
    from wbc.scenarios import autonomous

    arrays, goal, start = autonomous_run
    metrics = autonomous.motion_metrics(arrays, goal, start)
    distance = float(np.linalg.norm(goal - start))
    trapezoid_time = distance / autonomous.V_MAX  # lower bound of any v_max-limited motion
    quintic_time = 15 * distance / (8 * autonomous.V_MAX)
    assert trapezoid_time < metrics["arrival"] < quintic_time
    t = np.linspace(0, 3, 301)
    s = autonomous.quintic(distance, autonomous.V_MAX, t)
    assert np.max(np.gradient(s, t)) == pytest.approx(autonomous.V_MAX, rel=0.01)
    s = autonomous.trapezoid(distance, autonomous.V_MAX, 0.5, t)
    assert s[-1] == pytest.approx(distance) and np.max(np.diff(s) / 0.01) <= 0.2501


def test_autonomous_table_quotes_the_paper_and_names_the_set_up(tmp_path):
    """Who claims what: the ``paper`` column holds the paper's words only (quoted, or "—"),
    the tests' bounds are in ``project target``, and every row names robot and plant."""
    from wbc.scenarios import autonomous

    result = autonomous.reproduce(tmp_path, quick=True, progress=False)
    for row in result.table:
        assert row.paper.startswith(('"', "—")), row.paper
        assert not any(bound in row.paper for bound in ("<", "≤", "≥", "≈")), row.paper
        assert row.target, row.quantity
        assert row.setup.startswith("planar4, "), row.setup


# ---------------------------------------------------------------------------- resume


@pytest.fixture(scope="module")
def resume_runs(planar4):
    from wbc.scenarios import resume

    return {
        which: resume.resume_metrics(resume.simulate(planar4, which, 2.4)[0].arrays(), 2)
        for which in resume.RUNS
    }


def test_variable_stiffness_resumes_from_the_measured_state_without_force_build_up(resume_runs):
    from wbc.scenarios import resume

    vs, kept, free = (resume_runs[k] for k in ("variable_stiffness", "kept_state", "free"))
    # No build-up while held: a small push that grows by a fraction of the kept state's growth.
    assert vs["hold_force_late"] < 0.2 * kept["hold_force_late"]
    growth, kept_growth = (r["hold_force_late"] - r["hold_force_early"] for r in (vs, kept))
    assert growth < 0.25 * kept_growth
    # While held the command follows the measured (zero) speed: resume_gap plus what the law
    # adds in the 20 ms pull-back time, a tenth of the kept state's command at most ...
    assert resume.RESUME_GAP < vs["command_speed_late_in_hold"]
    assert vs["command_speed_late_in_hold"] < 0.1 * kept["command_speed_late_in_hold"]
    # ... so the release is no jump: the peak acceleration after it is no larger than the
    # same motion's own without a hold (times the factor), its jerk (the grip letting go is
    # a force step on the arm) a tenth of the kept state's at most.
    assert vs["peak_acceleration_after_release"] <= (
        resume.SMOOTH_FACTOR * free["peak_acceleration"]
    )
    assert vs["peak_jerk_after_release"] < 0.1 * kept["peak_jerk_after_release"]


def test_a_kept_velocity_state_breaks_the_resume_bound(resume_runs):
    # The same controller keeping its state while held (resume_gap=None, as before): the
    # command stays near v_max and the release is a jump the bound above rejects.
    from wbc.scenarios import autonomous, resume

    kept, free = resume_runs["kept_state"], resume_runs["free"]
    assert kept["command_speed_late_in_hold"] > 0.5 * autonomous.V_MAX
    assert kept["peak_acceleration_after_release"] > (
        resume.SMOOTH_FACTOR * free["peak_acceleration"]
    )


def test_time_indexed_tracker_builds_force_and_lurches(resume_runs):
    from wbc.scenarios import autonomous

    vs, tracker = resume_runs["variable_stiffness"], resume_runs["tracker"]
    assert tracker["hold_force_late"] > 1.3 * tracker["hold_force_early"]
    assert tracker["hold_force_max"] > 2.0 * vs["hold_force_max"]
    assert tracker["peak_speed_after_release"] > 3.0 * autonomous.V_MAX


# ---------------------------------------------------------------------------- cooperative


@pytest.fixture(scope="module")
def cooperative_runs(planar4):
    """Every controller at a soft (5e3 N/m) hand with one tick of delay and a stiff (5e4 N/m)
    hand with one and two: ``C_c`` at the true ``k_h`` is 6.7, 65.8 and 112.2 N·s/m, under and
    over the nominal 30 (and, with two ticks, over C_vi's clamp of 100)."""
    from wbc.scenarios import cooperative

    out = {}
    for k_h, delay in ((5000.0, 1), (50000.0, 1), (50000.0, 2)):
        for kind in cooperative.CONTROLLERS:
            log, hand = cooperative.simulate(planar4, kind, k_h, delay=delay)
            run = cooperative.energy_and_effort(planar4, log.arrays(), hand, delay)
            out[kind, k_h, delay] = run
    return out


def test_energy_is_bounded_by_the_switch_only_where_the_baselines_are_not(cooperative_runs):
    from wbc.scenarios import cooperative

    runs = cooperative_runs
    assert runs["scheme", 5000.0, 1]["true_frontier"] < cooperative.NOMINAL_DAMPING
    assert runs["scheme", 50000.0, 1]["true_frontier"] > cooperative.NOMINAL_DAMPING
    # Soft hand: the nominal damping and C_vi are stable on their own; the switch never fires.
    for kind in ("fixed_nominal", "no_switch", "scheme", "fixed_high"):
        assert runs[kind, 5000.0, 1]["energy_final"] < 1e-6
    assert runs["scheme", 5000.0, 1]["stability_switch_ticks"] == 0
    # Stiff hand: every baseline under the frontier sustains a limit cycle after the hand
    # stopped (joules, against the ~0.2 J the guided motion stores) ...
    for delay in (1, 2):
        for kind in ("fixed_low", "fixed_nominal", "no_switch"):
            assert runs[kind, 50000.0, delay]["energy_final"] > 1.0, (kind, delay)
        # ... the scheme comes back to rest without a violent transient, and it is the
        # switch that did it.
        scheme = runs["scheme", 50000.0, delay]
        assert scheme["energy_final"] < 1e-3 and scheme["energy_peak"] < 1.0, delay
        assert scheme["stability_switch_ticks"] > 0
    # With two ticks of delay Eq. 6 on the k_h estimate alone is not enough (the estimate
    # reads the moving hand as soft): the tank's raised stiffness is what keeps it stable.
    assert runs["switch_only", 50000.0, 2]["energy_final"] > 1.0
    assert runs["scheme", 50000.0, 2]["frontier_stiffness_max"] > 50000.0
    assert runs["fixed_high", 50000.0, 1]["energy_final"] < 1e-3


def test_the_scheme_never_damps_an_axis_below_its_own_floor(cooperative_runs):
    from wbc.controller.config import CooperativeConfig

    for (kind, _, _), run in cooperative_runs.items():
        if kind in ("switch_only", "scheme"):
            assert run["min_margin_to_own_floor"] >= 0.0  # damping ≥ C_s, every axis
            assert run["min_damping"] >= CooperativeConfig().min_damping


def test_damping_is_under_the_true_frontier_only_where_the_scheme_assumed_a_softer_hand(
    planar4, cooperative_runs
):
    """Issue 13's "damping never below the frontier on any axis", at the hand's *true* k_h.

    The switch meets the frontier at the stiffness it assumes on every tick: each tick under
    ``C_c(true k_h)`` is one where that assumption was below the true ``k_h`` (a hand moving
    with the EE shows no stiffness in its force increments). Told the true ``k_h`` as a floor
    (``human_stiffness_min``), the scheme never drops under it, still comes back to rest, and
    costs the hand less work than the fixed high damping.
    """
    from wbc.scenarios import cooperative

    for (kind, k_h, delay), run in cooperative_runs.items():
        if kind in ("switch_only", "scheme"):
            assert run["ticks_below_true_frontier_assuming_it"] == 0, (kind, k_h, delay)
    default = cooperative_runs["scheme", 50000.0, 2]
    assert default["ticks_below_true_frontier"] > 0  # the estimate reads the moving hand soft
    log, hand = cooperative.simulate(
        planar4, "scheme", 50000.0, delay=2, human_stiffness_floor=50000.0
    )
    told = cooperative.energy_and_effort(planar4, log.arrays(), hand, 2)
    assert told["ticks_below_true_frontier"] == 0
    assert np.min(log.arrays()["damping"]) > told["true_frontier"]
    assert told["energy_final"] < 1e-3 and told["energy_peak"] < 1.0
    assert told["human_work"] < cooperative_runs["fixed_high", 50000.0, 2]["human_work"]


def test_guidance_by_a_soft_hand_is_not_locked(cooperative_runs):
    """The damping felt while a soft hand guides is C_vi's (c_0 = 30 N·s/m, within its clamp),
    not the stiff surface's (C_s at 1e6 N/m is 1100 N·s/m at M = 5 kg)."""
    from wbc.controller.config import CooperativeConfig

    soft = cooperative_runs["scheme", 5000.0, 1]
    assert soft["guidance_damping_median"] <= 1.2 * CooperativeConfig().nominal_damping
    assert soft["guidance_damping_max"] <= CooperativeConfig().max_damping


def test_scheme_needs_much_less_human_effort_than_high_damping(cooperative_runs):
    for k_h in (5000.0, 50000.0):
        high, scheme = cooperative_runs["fixed_high", k_h, 1], cooperative_runs["scheme", k_h, 1]
        assert scheme["human_work"] < 0.3 * high["human_work"]
    soft_high = cooperative_runs["fixed_high", 5000.0, 1]
    soft = cooperative_runs["scheme", 5000.0, 1]
    assert soft["peak_force"] < 0.5 * soft_high["peak_force"]


# ---------------------------------------------------------------------------- unified


def test_unified_run_goes_through_every_mode(planar4):
    from wbc.scenarios import unified

    log, target = unified.simulate(planar4)
    a = log.arrays()
    m = unified.unified_metrics(a, target)
    t = a["t"]
    assert np.all(a["mode"][t < unified.HAND_RELEASE - 1e-9] == 0)
    assert np.all(a["mode"][t > unified.HAND_RELEASE + 2e-3] == 1)
    # The switch happens with the EE moving at speed, and it is bumpless: the joint command
    # does not jump, the commanded EE acceleration is ordinary, and its jerk is no more than
    # the released hand's force step itself causes (Δf/(M T); a state reseeded at the switch,
    # or a kept state 0.05 m/s off, would add ~5e4 m/s³).
    assert m["speed_at_switch"] > 0.5 * unified.V_MAX
    # (The joint command may jump up to twice its 99th-percentile tick: the autonomous law
    # starts pulling back the cooperative state's lead over the measured motion, 20 ms.)
    assert m["command_jump_at_switch"] < 2.0 * m["command_jump_typical"]
    assert m["command_acceleration_at_switch"] < m["command_acceleration_p99"]
    assert m["command_jerk_at_switch"] <= 1.2 * m["force_step_jerk"]
    # The collision happens while the forearm is there, is reacted to, stays harmless.
    assert unified.FOREARM_ON <= m["impact_time"] < unified.FOREARM_OFF
    assert 0.5 < m["peak_force"] < 0.5 * collision.PAIN_THRESHOLD
    assert a["contact_active"][(t > unified.FOREARM_ON) & (t < unified.FOREARM_OFF)].any()
    assert not a["contact_active"][t > unified.FOREARM_OFF + 0.2].any()
    # Then it resumes and arrives, never faster than v_max.
    assert m["peak_speed_autonomous"] <= 1.02 * unified.V_MAX
    assert m["final_error"] < 2e-3
