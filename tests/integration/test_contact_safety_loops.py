"""Issue 10's observed failures, closed-loop on the simulation plant, every method.

In every tick where the controller holds a contact over a touching link, the *commanded*
normal velocity at the plant's true contact point is ≥ ``min(0, nᵀ ṗ_c) − 1e-9`` m/s
(:func:`contact_loops.run_contact_loop`). The plant's actual normal velocity there is
reported beside it (printed with ``pytest -s``, and in every failure message): the velocity
servo lags the command, so it is not bound. Every case runs on planar4 and on the Panda
with ``kkt``, ``paper``, ``osqp`` and ``proxsuite``; loops are short (a few hundred 1 ms
ticks) so that the module stays a couple of minutes on the 2-core VM.
"""

import dataclasses
from functools import cache

import numpy as np
import pytest
from contact_loops import LoopRecord, forearm, place_in_path, run_contact_loop

import wbc
from wbc.controller.config import ContactSafetyConfig, ControllerConfig
from wbc.scenarios import collision
from wbc.scenarios.provenance import base_config
from wbc.solvers.damping import AdaptiveDamping

METHODS = ("kkt", "paper", "osqp", "proxsuite")
ROBOTS = ("planar4", "panda")
TOL = 1e-9
PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
Q_PLANAR = collision.START_Q
TASK_PLANAR = collision.TASK_VELOCITY
Q_PANDA = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
TASK_PANDA = np.array([0.0, 0.0, -0.4, 0.0, 0.0, 0.0])
#: Per robot: arm, start, task, struck link, ticks to the strike, point along the link,
#: obstacle shape (planar: the collision scenario's forearm; Panda: a fist-sized sphere).
SETUPS = {
    "planar4": (PLANAR, Q_PLANAR, TASK_PLANAR, 2, 90, 1.0, {}),
    "panda": (PANDA, Q_PANDA, TASK_PANDA, 4, 80, 0.5, {"half": 0.0}),
}


@cache
def _centre(robot: str, q0: tuple, link: int, lead: int, along: float) -> np.ndarray:
    arm, _, task, *_ = SETUPS[robot]
    return place_in_path(arm, np.array(q0), task, link, lead, along=along)


def hit(
    robot: str,
    method: str,
    ticks: int = 300,
    q0: np.ndarray | None = None,
    links: tuple[int, ...] | None = None,
    stiff: bool = False,
    leads: tuple[int, ...] | None = None,
    arm: wbc.Robot | None = None,
    **kwargs,
) -> LoopRecord:
    """The task drives ``links`` (default: the struck link) into obstacles in their path,
    each met about ``leads`` ticks in (default: the set-up's)."""
    default_arm, q_default, task, link, lead, along, shape = SETUPS[robot]
    q0 = q_default if q0 is None else q0
    loop = {k: kwargs.pop(k) for k in ("use_point", "measure", "report") if k in kwargs}
    obstacles = []
    links = links or (link,)
    for struck, ticks_in in zip(links, leads or (lead,) * len(links), strict=True):
        if arm is None:
            centre = _centre(robot, tuple(q0), struck, ticks_in, along)
        else:
            centre = place_in_path(arm, q0, task, struck, ticks_in, along=along)
        obstacle = forearm(centre, **shape)
        if stiff:  # held firmly: the arm stalls against it
            obstacle = dataclasses.replace(obstacle, hold_stiffness=5e3, hold_damping=300.0)
        obstacles.append(obstacle)
    config = ControllerConfig(method=method, **kwargs)
    arm = default_arm if arm is None else arm
    return run_contact_loop(arm, config, q0, obstacles, ticks, task, **loop)


def assert_never_pushes_in(rec: LoopRecord, name: str, checks: int = 50) -> None:
    print("\n" + rec.line(name))
    assert rec.checked > checks, rec.line(name)
    assert rec.margin >= -TOL, rec.line(name)


def first_contact_tick(rec: LoopRecord) -> int:
    return next(k for k, cmd in enumerate(rec.commands) if cmd.contacts)


@cache
def clean(robot: str, method: str) -> LoopRecord:
    return hit(robot, method)


# ---------------------------------------------------------------------------- point, no point
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_contact_with_its_point_is_never_pushed_in(method, robot):
    assert_never_pushes_in(clean(robot, method), f"{robot} point {method}")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_contact_without_point_protects_the_whole_link(method, robot):
    """``Contact(link, force)``: the real point (anywhere on the link) is never pushed in."""
    rec = hit(robot, method, use_point=False)
    assert_never_pushes_in(rec, f"{robot} no point {method}")


# ---------------------------------------------------------------------------- neighbours
def _on_both_neighbours(_: int, contacts: tuple) -> tuple:
    """Each report also seen by the next link's skin: half the force on each."""
    out = []
    for c in contacts:
        half = 0.5 * np.asarray(c.force)
        other = c.link + 1 if c.link < 4 else c.link - 1
        out += [wbc.Contact(c.link, half, point=c.point), wbc.Contact(other, half, c.point)]
    return tuple(out)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_one_touch_reported_by_neighbouring_links_is_one_contact(method, robot):
    """Both skins around the touch report half of it (planar: links 2 and 3, whose capsules
    share the sphere at joint 3; Panda: links 4 and 5)."""
    rec = hit(robot, method, report=_on_both_neighbours)
    assert_never_pushes_in(rec, f"{robot} neighbours {method}")
    merged = {s.links for cmd in rec.commands for s in cmd.contacts}
    assert any(len(links) == 2 for links in merged), merged
    assert all(len(cmd.contacts) <= 2 for cmd in rec.commands)
    assert max(np.diff(rec.force)) < 5.0  # no 10 → 45 N jump in one tick


# ---------------------------------------------------------------------------- limits
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_joint_past_its_position_limit_in_contact_recovers_without_pushing_in(method, robot):
    """Joint 1 starts 0.05 rad past its upper limit: still past it when the strike comes."""
    arm, q0 = SETUPS[robot][:2]
    q0 = q0.copy()
    q0[0] = arm.position_upper[0] + 0.05
    rec = hit(robot, method, q0=q0)
    assert_never_pushes_in(rec, f"{robot} past limit {method}")
    onset = first_contact_tick(rec)
    assert onset < 0.05 / 0.1 / 1e-3  # recovery at 0.1 rad/s: not yet back in range
    assert all(cmd.qdot[0] <= 0.1 + 1e-9 for cmd in rec.commands)  # gentle, never a slam


#: The distal joint whose limit is put where the joint is at the contact onset, and which
#: limit: planar4's last joint (lower: free motion and reaction both turn it down), the
#: Panda's joint 5 (upper: free motion turns it down to the limit, the reaction up).
DISTAL_JOINT = {"planar4": (3, "lower"), "panda": (4, "upper")}


def _distal_joint_at_its_limit(robot: str) -> wbc.Robot:
    """A copy of the arm whose distal joint's limit binds once the contact begins."""
    arm, (j, side) = wbc.load_robot(robot), DISTAL_JOINT[robot]
    free = clean(robot, "kkt")
    limits = arm.model.lowerPositionLimit if side == "lower" else arm.model.upperPositionLimit
    limits[j] = free.q[first_contact_tick(free)][j]
    return arm


def _at_limit(arm: wbc.Robot, robot: str, rec: LoopRecord, k: int) -> bool:
    """The joint is within its limits and its command sits on the one-period bound (beyond
    the limit, the plant's lag, it is recovering: level (a′), below the contact)."""
    j, side = DISTAL_JOINT[robot]
    period, qdot, q = ControllerConfig().period, rec.commands[k].qdot[j], rec.q[k][j]
    if side == "lower":
        lower = arm.position_lower[j]
        return q >= lower and qdot <= (lower - q) / period + 1e-9
    upper = arm.position_upper[j]
    return q <= upper and qdot >= (upper - q) / period - 1e-9


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_distal_joint_at_its_limit_keeps_the_reaction(method, robot):
    """A distal joint at its position limit: the reaction is not switched off (uniform
    scaling gave α = 0 before), and the contact is met as often as without the limit."""
    arm = _distal_joint_at_its_limit(robot)
    rec = hit(robot, method, arm=arm)
    assert_never_pushes_in(rec, f"{robot} distal at limit {method}")
    ticks = sorted(rec.contact_ticks)
    at_limit = [k for k in ticks if _at_limit(arm, robot, rec, k)]
    assert at_limit  # the limit did bind while in contact
    for k in at_limit:
        state, solve = rec.commands[k].contacts[0], rec.commands[k].solve
        assert solve.task_scale > 0.0
        assert solve.contact_residual < np.linalg.norm(state.velocity) or not state.velocity.any()
    free = clean(robot, method)
    met = np.mean([rec.commands[k].solve.contact_residual <= 1e-6 for k in ticks])
    met_free = np.mean(
        [free.commands[k].solve.contact_residual <= 1e-6 for k in free.contact_ticks]
    )
    print(
        f"{robot} distal at limit {method}: {len(at_limit)} ticks at the limit, contact met "
        f"in {met:.0%} of contact ticks ({met_free:.0%} without the limit)"
    )
    assert met >= met_free - 0.1


# ---------------------------------------------------------------------------- pinch
#: Struck links, ticks to each strike, and the touching links held at once at the pinch's
#: worst: planar4, three (links 2 and 4, and link 3 next to link 2's touch, which joins that
#: contact as a member: two equalities, 4 rows on 4 joints, beside the rows of three touching
#: links); Panda, two (links 4 and 7).
PINCHES = {"planar4": ((2, 4), (90, 120), 3), "panda": ((4, 7), (80, 100), 2)}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_a_pinch_drives_no_contact_into_its_obstacle(method, robot):
    """Two obstacles struck one after the other, the arm held between them."""
    links, leads, contacts = PINCHES[robot]
    rec = hit(robot, method, links=links, leads=leads)
    assert_never_pushes_in(rec, f"{robot} pinch {method}")
    held = max(sum(len(state.links) for state in cmd.contacts) for cmd in rec.commands)
    assert held >= contacts
    assert max(len(cmd.contacts) for cmd in rec.commands) >= 2  # two bodies: two contacts


# ---------------------------------------------------------------------------- glitch
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_a_glitched_qdot_sample_at_onset_adds_no_penetration(method, robot):
    """10 rad/s on one joint in the onset tick's measurement: same peak force as without."""
    onset = first_contact_tick(clean(robot, method))

    def glitch(k, qdot):
        if k == onset:
            qdot[1] += 10.0
        return qdot

    rec = hit(robot, method, measure=glitch)
    assert_never_pushes_in(rec, f"{robot} glitch {method}")
    assert rec.peak <= clean(robot, method).peak * 1.01 + 0.1


# ---------------------------------------------------------------------------- sensor faults
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_an_absurd_contact_sample_is_a_fault_and_adds_no_penetration(method, robot):
    """One 1e12 N contact sample five ticks into the contact: reported, rows still held."""
    fault = first_contact_tick(clean(robot, method)) + 5

    def corrupt(k, contacts):
        if k != fault or not contacts:
            return contacts
        c = contacts[0]
        return (wbc.Contact(c.link, np.asarray(c.force) * 1e12, c.point), *contacts[1:])

    rec = hit(robot, method, report=corrupt)
    assert_never_pushes_in(rec, f"{robot} contact fault {method}")
    assert rec.commands[fault].sensor_faults, rec.commands[fault].sensor_faults
    assert rec.peak <= clean(robot, method).peak * 1.05 + 1.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_one_absurd_force_sample_is_a_fault_not_a_lunge(method, robot):
    """A 1e12 N EE sample at tick 10 (cooperative mode): reported, and the EE stays put."""
    arm, q0 = SETUPS[robot][:2]

    def force(k):
        return np.full(arm.m, 1e12) if k == 10 else np.zeros(arm.m)

    config = ControllerConfig(method=method)
    rec = run_contact_loop(arm, config, q0, [], 200, None, ee_force=force)
    assert rec.commands[10].sensor_faults == ("ee_force",)
    assert all(not c.sensor_faults for k, c in enumerate(rec.commands) if k != 10)
    assert np.max(np.linalg.norm(np.array(rec.ee) - rec.ee[0], axis=1)) < 1e-6


# ---------------------------------------------------------------------------- singular stall
#: Per robot: start, task velocity, struck link, ticks to the strike. Planar: the EE task
#: pulls along x while link 2 is held, stretching joints 3–4 until ``J N`` is singular.
STALLS = {
    "planar4": (np.array([0.3, 0.6, -0.4, 0.5]), np.array([0.25, 0.0]), 2, 60),
    "panda": (Q_PANDA, TASK_PANDA, 4, 80),
}


def stall(robot: str, method: str, adaptive: bool) -> tuple[LoopRecord, float]:
    """A firmly held obstacle, the task still pulling; the largest tick-to-tick change of
    the command while in contact (rad/s per 1 ms tick, :func:`_largest_steady_change`)."""
    arm = SETUPS[robot][0]
    q0, task, link, lead = STALLS[robot]
    shape = SETUPS[robot][6]
    centre = place_in_path(arm, q0, task, link, lead, along=SETUPS[robot][5])
    held = dataclasses.replace(forearm(centre, **shape), hold_stiffness=5e3, hold_damping=300.0)
    # The controller damps singular configurations by default; None: the constant ε.
    options = {"adaptive_damping": AdaptiveDamping() if adaptive else None}
    config = ControllerConfig(method=method, solver_options=options)
    rec = run_contact_loop(arm, config, q0, [held], 600, task)
    return rec, _largest_steady_change(rec)


def _largest_steady_change(rec: LoopRecord, settle: int = 5) -> float:
    """Largest ``|q̇_k − q̇_{k−1}|∞`` (rad/s) over ticks at least ``settle`` ticks after the
    last change of the contact set (an onset or a release is a step, not a chatter)."""

    def key(cmd):
        return tuple(s.links for s in cmd.contacts), cmd.remembered_points

    largest, steady = 0.0, -1
    for k in range(1, len(rec.commands)):
        steady = steady + 1 if key(rec.commands[k]) == key(rec.commands[k - 1]) else 0
        if steady >= settle and rec.commands[k].contacts:
            change = np.abs(rec.commands[k].qdot - rec.commands[k - 1].qdot).max()
            largest = max(largest, float(change))
    return largest


def test_a_stalled_planar_arm_chatters_with_a_constant_small_regularisation():
    # What the adaptive damping fixes: joint 4 swings between its velocity limits.
    _, jumps = stall("planar4", "kkt", adaptive=False)
    print(f"\nplanar4 stall kkt, constant ε: largest command change {jumps:.3g} rad/s per tick")
    assert jumps > 5.0


# ``paper`` on the Panda used to alternate between a task-scaled form (α down to 0.002) and
# the lexicographic solve, a 1.46 rad/s step; the closed forms now go straight to the
# lexicographic solve when their exact form misses a level (docs/safety_model.md).
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_an_arm_stalled_against_a_contact_stays_smooth(method, robot):
    """With the adaptive damping the command changes smoothly tick to tick at the
    singular configuration, and never pushes in."""
    rec, jumps = stall(robot, method, adaptive=True)
    assert_never_pushes_in(rec, f"{robot} stall {method}")
    print(f"{robot} stall {method}: largest command change {jumps:.3g} rad/s per tick")
    assert jumps < 1.0, rec.line(f"{robot} stall {method}")


# ---------------------------------------------------------------------------- second strike
# The scenario's default forearm is ISO/TS 15066's (2 kg, 40 N/mm): link 2 knocks it away
# and, without the contact zones (wbc.controller.contact_zone), the task folded link 3 onto
# it 0.1 s later (kkt: first peak 156.6 N, then 124.3 N).
@pytest.mark.parametrize("method", METHODS)
def test_planar_collision_with_the_default_release_rule_does_not_strike_twice(method):
    """The paper's collision, controller defaults (50 ms release), 1 s after the impact,
    with the non-penetration and memory rows on (the scenario's controller takes its
    contact safety from the base configuration, ``collision_arm.collision_controller``)."""
    with_rows = ControllerConfig(contact_safety=ContactSafetyConfig(enforce_rows=True))
    setup = collision.collision_setup(PLANAR, method)
    m_c, c_c = collision.REACTION_SETS[0]
    with base_config(with_rows):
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
    line = (
        f"planar {method}: first peak {metrics['first_peak_force']:.1f} N, later "
        f"{metrics['restrike_force']:.1f} N (limit {metrics['restrike_limit']:.1f} N)"
    )
    print("\n" + line)
    assert np.isfinite(metrics["first_contact_end"]), line  # the first contact did end ...
    assert not metrics["restrike"], line  # ... and nothing later struck harder than the limit


@pytest.mark.parametrize("method", METHODS)
def test_panda_does_not_strike_twice_after_release(method):
    rec = hit("panda", method, ticks=1200)
    force = np.array(rec.force)
    start = int(np.argmax(force > 1.0))
    end = start + int(np.argmax(force[start:] <= 1.0))
    first = force[start:end].max()
    later = force[end:].max() if end > start else 0.0
    line = f"panda {method}: first {first:.1f} N, later {later:.1f} N; " + rec.line("")
    print("\n" + line)
    assert end > start, line
    assert later <= min(50.0, max(first, 10.0)), line
    assert rec.margin >= -TOL, line


# ---------------------------------------------------------------------------- onset clip
@pytest.mark.parametrize("robot", ROBOTS)
def test_clip_onset_stops_the_inward_motion_at_once(robot):
    """The clip option: no commanded inward motion at all at the point, lower peak."""
    clip = ContactSafetyConfig(clip_onset=True)
    clipped = hit(robot, "kkt", contact_safety=clip)
    free = clean(robot, "kkt")
    print("\n" + clipped.line(f"{robot} clipped") + "\n" + free.line(f"{robot} free"))
    assert clipped.margin >= -TOL
    assert clipped.peak <= free.peak
