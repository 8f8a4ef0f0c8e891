"""An EE task velocity that points out of reach: the arm stretches and rests, it does not chatter.

The collision scenario's no-reaction run (``wbc reproduce collision``) keeps asking the planar
arm's EE for 2.5 m/s along ``+x`` long after it passed the forearm. The arm stretches out to
its singular configuration; with the constant ``ε = 1e-9`` the command then flipped between
its velocity limits from one tick to the next (16 rad/s per 1 ms tick), the plants' servo
saturated and the joints whipped to 29 rad/s, which the momentum observer took for contacts.
The controller now damps singular configurations by default (:mod:`wbc.solvers.damping`,
docs/safety_model.md "Regularisation near singularities").

The loop is kinematic (the measured ``q̇`` is the last command), so any chatter is the
controller's own. With the task velocity constant, a command may change from one tick to the
next only as much as one tick of motion (at most ``T · 8`` rad) changes the configuration it
is computed at: :data:`STEP_BOUND` is a tenth of the 16 rad/s flip. The closed forms stay
under it from the first tick; the QP methods still flip on their way into the singularity
(their box-constrained least squares picks between far-apart joint motions of almost the same
EE velocity while the bounds bind, docs/safety_model.md) and are held to it once stretched.
"""

from __future__ import annotations

import numpy as np
import pytest

import wbc

T = 1e-3
#: The collision scenario's start and task (wbc/scenarios/collision_arm.py).
START_Q = np.array([2.37, 0.75, -0.17, -1.72])
TASK = np.array([2.5, 0.0])
TICKS = 1500
#: Largest accepted change of the command from one tick to the next (rad/s).
STEP_BOUND = 1.6
#: The QP methods are checked over the last ticks, once the arm is stretched.
SETTLED = 400
CLOSED_FORMS = ("kkt", "paper")
QP_METHODS = ("osqp", "proxsuite")


def out_of_reach_loop(method: str, solver_options: dict | None = None) -> np.ndarray:
    """The commands (``TICKS × 4``) of planar4 driven out of reach, contacts ignored."""
    robot = wbc.load_robot("planar4")
    config = wbc.ControllerConfig(
        method=method, react_to_contacts=False, solver_options=solver_options or {}
    )
    controller = wbc.UnifiedController(robot, config)
    q, qdot = START_Q.copy(), np.zeros(robot.nv)
    out = np.zeros((TICKS, robot.nv))
    for k in range(TICKS):
        out[k] = controller.step(q, qdot, mode="cooperative", task_velocity=TASK).qdot
        qdot = out[k]
        q = q + T * qdot
    return out


def largest_step(commands: np.ndarray) -> float:
    return float(np.abs(np.diff(commands, axis=0)).max())


@pytest.mark.parametrize("method", CLOSED_FORMS + QP_METHODS)
def test_with_a_constant_small_regularisation_the_command_chatters(method):
    # The failure the default damping removes (so the tests below can fail).
    commands = out_of_reach_loop(method, {"adaptive_damping": None})
    assert largest_step(commands[-SETTLED:]) > 10.0


@pytest.mark.parametrize("method", CLOSED_FORMS)
def test_the_closed_forms_never_chatter(method):
    commands = out_of_reach_loop(method)
    assert largest_step(commands) < STEP_BOUND


@pytest.mark.parametrize("method", QP_METHODS)
def test_the_qp_methods_rest_stretched_without_chatter(method):
    commands = out_of_reach_loop(method)
    assert largest_step(commands[-SETTLED:]) < STEP_BOUND


@pytest.mark.parametrize("method", CLOSED_FORMS + QP_METHODS)
def test_the_arm_ends_stretched_towards_the_task(method):
    """Where the task can't be met the arm comes as close as it can: stretched out (the
    distal joints straight), turning on towards ``+x`` at a few tenths of a rad/s."""
    robot = wbc.load_robot("planar4")
    commands = out_of_reach_loop(method)
    q = START_Q + T * commands.sum(axis=0)
    assert np.abs(q[1:]).max() < 0.01
    assert np.abs(commands[-1, 1:]).max() < 0.05
    assert -1.0 < commands[-1, 0] < 0.0  # the whole arm still turns towards +x
    reach = float(np.linalg.norm(robot.ee_position(np.zeros(4))[:2]))
    assert np.linalg.norm(robot.ee_position(q)[:2]) > reach - 1e-3
