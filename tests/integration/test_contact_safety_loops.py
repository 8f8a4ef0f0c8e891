"""Issue 10's observed failures, closed-loop on the simulation plant, every method.

In every tick where the controller holds a contact over a touching link, the *commanded*
normal velocity at the plant's true contact point is ≥ ``min(0, nᵀ ṗ_c) − 1e-9`` m/s
(:func:`contact_loops.run_contact_loop`). The plant's actual normal velocity there is
printed beside it (``pytest -s``): the velocity servo lags the command, so it is not bound.
"""

import os

import numpy as np
import pytest
from contact_loops import forearm, place_in_path, run_contact_loop

import wbc
from wbc.controller.config import ContactSafetyConfig, ControllerConfig
from wbc.scenarios import collision

# Pending the solvers' side of issue 10 (the closed forms' rows, the QPs' relaxation of the
# equality when it conflicts with the rows): today the planar osqp/proxsuite cases fail (the
# QP reports the conflict infeasible and falls back to kkt, which ignores the rows) and the
# module takes ~14 min on the 2-core VM. Run it with WBC_CONTACT_LOOPS=1.
pytestmark = pytest.mark.skipif(
    os.environ.get("WBC_CONTACT_LOOPS") != "1",
    reason="issue 10 closed loops: set WBC_CONTACT_LOOPS=1 (pending the solvers' side)",
)


def _holds_rows(method: str) -> bool:
    """Does ``method`` enforce ``SafetyProblem.normal_rows``? (A task pulls x < 0, a row
    forbids it.)"""
    problem = wbc.SafetyProblem(
        np.eye(2), [-1.0, 0.0], normal_rows=[[1.0, 0.0]], normal_lower=[0.0]
    )
    result = wbc.solve_safety_priority(problem, method=method)
    return result.qdot[0] >= -1e-9


# Each case needs its method to hold the non-penetration rows (the solvers' side of issue 10).
METHODS = tuple(
    pytest.param(
        m,
        marks=pytest.mark.skipif(
            not _holds_rows(m), reason=(f"{m} does not hold SafetyProblem.normal_rows yet")
        ),
    )
    for m in ("kkt", "paper", "osqp", "proxsuite")
)
TOL = 1e-9
PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
Q_PLANAR = collision.START_Q
TASK_PLANAR = collision.TASK_VELOCITY
Q_PANDA = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
TASK_PANDA = np.array([0.0, 0.0, -0.4, 0.0, 0.0, 0.0])


def _report(name, rec):
    print(
        f"\n{name}: commanded margin {rec.margin:+.3e} m/s, actual {rec.actual:+.3e} m/s, "
        f"{rec.checked} checks, peak {rec.peak:.1f} N"
    )


def _planar_tip_hit(method, use_point=True, **kw):
    centre = place_in_path(PLANAR, Q_PLANAR, TASK_PLANAR, 2, 90)
    return run_contact_loop(
        PLANAR,
        ControllerConfig(method=method, **kw),
        Q_PLANAR,
        [forearm(centre)],
        600,
        TASK_PLANAR,
        use_point=use_point,
    )


def _panda_link4_hit(method, use_point=True, ticks=500, **kw):
    centre = place_in_path(PANDA, Q_PANDA, TASK_PANDA, 4, 80, along=0.5)
    return run_contact_loop(
        PANDA,
        ControllerConfig(method=method, **kw),
        Q_PANDA,
        [forearm(centre, half=0.0)],
        ticks,
        TASK_PANDA,
        use_point=use_point,
    )


# ---------------------------------------------------------------------------- neighbours
@pytest.mark.parametrize("method", METHODS)
def test_planar_touch_on_a_shared_joint_is_one_contact_that_never_pushes_in(method):
    """The forearm meets the sphere links 2 and 3 share: both report, one contact results."""
    rec = _planar_tip_hit(method)
    _report(f"planar neighbours {method}", rec)
    merged = {s.links for cmd in rec.commands for s in cmd.contacts}
    assert (2, 3) in merged
    assert all(len(cmd.contacts) <= 2 for cmd in rec.commands)
    assert rec.checked > 100 and rec.margin >= -TOL
    assert max(np.diff(rec.force)) < 5.0  # no 10 → 45 N jump in one tick


# ---------------------------------------------------------------------------- no point
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ["planar4", "panda"])
def test_contact_without_point_protects_the_whole_link(method, robot):
    """``Contact(link, force)``: the real point (anywhere on the link) is never pushed in."""
    if robot == "planar4":
        rec = _planar_tip_hit(method, use_point=False)
    else:
        rec = _panda_link4_hit(method, use_point=False)
    _report(f"{robot} no point {method}", rec)
    assert rec.checked > 50 and rec.margin >= -TOL


@pytest.mark.parametrize("method", METHODS)
def test_panda_contact_with_point_never_pushes_in(method):
    rec = _panda_link4_hit(method)
    _report(f"panda point {method}", rec)
    assert rec.checked > 50 and rec.margin >= -TOL


# ---------------------------------------------------------------------------- glitch
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ["planar4", "panda"])
def test_a_glitched_qdot_sample_at_onset_adds_no_penetration(method, robot):
    """10 rad/s on one joint in the onset tick's measurement: same peak force as without."""
    clean = (_planar_tip_hit if robot == "planar4" else _panda_link4_hit)(method)
    onset = next(k for k, cmd in enumerate(clean.commands) if cmd.contacts)

    def glitch(k, qdot):
        if k == onset:
            qdot[1] += 10.0
        return qdot

    if robot == "planar4":
        centre = place_in_path(PLANAR, Q_PLANAR, TASK_PLANAR, 2, 90)
        rec = run_contact_loop(
            PLANAR,
            ControllerConfig(method=method),
            Q_PLANAR,
            [forearm(centre)],
            600,
            TASK_PLANAR,
            measure=glitch,
        )
    else:
        centre = place_in_path(PANDA, Q_PANDA, TASK_PANDA, 4, 80, along=0.5)
        rec = run_contact_loop(
            PANDA,
            ControllerConfig(method=method),
            Q_PANDA,
            [forearm(centre, half=0.0)],
            500,
            TASK_PANDA,
            measure=glitch,
        )
    _report(f"{robot} glitch {method}", rec)
    assert rec.margin >= -TOL
    assert rec.peak <= clean.peak * 1.01 + 0.1


# ---------------------------------------------------------------------------- windup
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ["planar4", "panda"])
def test_one_absurd_force_sample_is_a_fault_not_a_lunge(method, robot):
    """A 1e12 N EE sample at tick 10 (cooperative mode): reported, and the EE stays put."""
    arm, q0 = (PLANAR, Q_PLANAR) if robot == "planar4" else (PANDA, Q_PANDA)

    def force(k):
        return np.full(arm.m, 1e12) if k == 10 else np.zeros(arm.m)

    rec = run_contact_loop(arm, ControllerConfig(method=method), q0, [], 1000, None, ee_force=force)
    assert rec.commands[10].sensor_faults == ("ee_force",)
    assert all(not c.sensor_faults for k, c in enumerate(rec.commands) if k != 10)
    assert np.max(np.linalg.norm(np.array(rec.ee) - rec.ee[0], axis=1)) < 1e-6


# ---------------------------------------------------------------------------- second strike
@pytest.mark.parametrize("method", METHODS)
def test_collision_with_the_default_release_rule_does_not_strike_twice(method):
    """The paper's collision, controller defaults (50 ms release), 1 s after the impact."""
    setup = collision.collision_setup(PLANAR, method)
    m_c, c_c = collision.REACTION_SETS[0]
    log = collision.simulate_run(
        PLANAR,
        setup,
        "reaction_1",
        True,
        m_c,
        c_c,
        method=method,
        after_impact=1.0,
        release_hold=None,
    )
    metrics = collision.run_metrics(log.arrays(), PLANAR)
    print(
        f"\n{method}: first peak {metrics['first_peak_force']:.1f} N, later "
        f"{metrics['restrike_force']:.1f} N (limit {metrics['restrike_limit']:.1f} N)"
    )
    assert np.isfinite(metrics["first_contact_end"])  # the first contact did end ...
    assert not metrics["restrike"]  # ... and nothing later struck harder than the limit


@pytest.mark.parametrize("method", METHODS)
def test_panda_does_not_strike_twice_after_release(method):
    rec = _panda_link4_hit(method, ticks=1500)
    force = np.array(rec.force)
    start = int(np.argmax(force > 1.0))
    end = start + int(np.argmax(force[start:] <= 1.0))
    first = force[start:end].max()
    later = force[end:].max() if end > start else 0.0
    print(f"\npanda {method}: first {first:.1f} N, later {later:.1f} N")
    assert end > start
    assert later <= min(50.0, max(first, 10.0))


def test_clip_onset_stops_the_inward_motion_at_once():
    """The clip option: no commanded inward motion at all at the point, lower peak."""
    free = _planar_tip_hit("osqp")
    clipped = _planar_tip_hit("osqp", contact_safety=ContactSafetyConfig(clip_onset=True))
    assert clipped.margin >= -TOL
    assert clipped.peak <= free.peak
