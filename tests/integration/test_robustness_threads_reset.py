"""Threads, reset, determinism and a quiet stdout: what a controller promises about its state.

* Controllers built on one shared ``Robot`` never share a ``pinocchio.Data``: in parallel
  threads each computes exactly the commands it computes alone.
* ``reset()`` restores a fresh controller, solver warm starts included.
* Fresh controllers given identical inputs give bit-identical commands (``kkt``, ``paper``,
  ``osqp``); ``proxsuite`` within the tolerance the README states (1e-8 rad/s).
* ``method="osqp"`` writes nothing to stdout (OSQP's C code prints polishing notes itself).
"""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest

import wbc
from wbc.defaults import DEFAULT_PERIOD

PANDA = wbc.load_robot("panda")
Q0 = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
T = DEFAULT_PERIOD  # the controller's default T_s
#: README, "Failure behaviour": two fresh ProxSuite controllers may differ by this much.
PROXSUITE_TOLERANCE = 1e-8


def closed_loop(controller: wbc.UnifiedController, ticks: int, phase: float = 0.0) -> np.ndarray:
    """Commands of a kinematic closed loop: a pulling hand, then a 40 N push on link 4."""
    q, qdot = Q0.copy(), np.zeros(PANDA.nv)
    out = np.zeros((ticks, PANDA.nv))
    for k in range(ticks):
        force = np.zeros(6)
        force[:3] = 5.0 * np.sin(0.01 * k + phase + np.arange(3))
        contacts = [wbc.Contact(4, np.array([0.0, 40.0, -10.0]))] if 100 <= k < 200 else []
        command = controller.step(q, qdot, ee_force=force, contacts=contacts)
        out[k] = command.qdot
        qdot = command.qdot
        q = q + T * qdot
    return out


def test_controllers_sharing_a_robot_do_not_share_its_data():
    a, b = wbc.UnifiedController(PANDA), wbc.UnifiedController(PANDA)
    assert a.robot.data is not PANDA.data
    assert a.robot.data is not b.robot.data
    assert a.robot.model is PANDA.model  # the model itself is shared, not copied
    before = PANDA.data.oMi[3].translation.copy()
    a.step(Q0 + 0.3, np.zeros(PANDA.nv))
    np.testing.assert_array_equal(PANDA.data.oMi[3].translation, before)


def test_with_own_data_computes_the_same_kinematics():
    view = PANDA.with_own_data()
    q = Q0 + 0.1
    np.testing.assert_array_equal(view.ee_jacobian(q), PANDA.ee_jacobian(q))
    np.testing.assert_array_equal(view.ee_position(q), PANDA.ee_position(q))


def test_controllers_in_parallel_threads_compute_what_they_compute_alone():
    ticks, phases = 400, (0.0, 1.0, 2.0, 3.0)
    alone = [closed_loop(wbc.UnifiedController(PANDA), ticks, p) for p in phases]
    results: dict[int, np.ndarray] = {}
    start = threading.Barrier(len(phases))

    def work(i: int) -> None:
        controller = wbc.UnifiedController(PANDA)
        start.wait()
        results[i] = closed_loop(controller, ticks, phases[i])

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible: interleave the ticks
    try:
        threads = [threading.Thread(target=work, args=(i,)) for i in range(len(phases))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    for i in range(len(phases)):
        np.testing.assert_array_equal(results[i], alone[i])


def no_budget(method: str) -> dict[str, object]:
    """A QP method without its time budget: determinism assumes the budget is not hit
    (README, "Determinism"), and a feasible tick next to the non-penetration rows can need
    more than one chunk of iterations on a loaded machine."""
    return {"time_budget": None} if method in ("osqp", "proxsuite") else {}


@pytest.mark.parametrize("method", ["kkt", "paper", "osqp", "proxsuite"])
def test_reset_restores_a_fresh_controller(method):
    config = wbc.ControllerConfig(method=method, solver_options=no_budget(method))
    fresh = closed_loop(wbc.UnifiedController(PANDA, config), 300)
    used = wbc.UnifiedController(PANDA, config)
    closed_loop(used, 150)  # stops in the middle of the push: live solvers, warm starts
    used.reset()
    again = closed_loop(used, 300)
    if method == "proxsuite":
        np.testing.assert_allclose(again, fresh, rtol=0.0, atol=PROXSUITE_TOLERANCE)
    else:
        np.testing.assert_array_equal(again, fresh)


@pytest.mark.parametrize("method", ["kkt", "paper", "osqp", "proxsuite"])
def test_fresh_controllers_give_identical_commands(method):
    config = wbc.ControllerConfig(method=method, solver_options=no_budget(method))
    runs = [closed_loop(wbc.UnifiedController(PANDA, config), 300) for _ in range(3)]
    assert np.any(runs[0] != 0.0)
    for other in runs[1:]:
        if method == "proxsuite":
            np.testing.assert_allclose(other, runs[0], rtol=0.0, atol=PROXSUITE_TOLERANCE)
        else:
            np.testing.assert_array_equal(other, runs[0])


@pytest.mark.parametrize("unbuffered", ["", "1"])
def test_osqp_writes_nothing_to_stdout(unbuffered):
    # In a child process with a real (buffered or unbuffered) stdout, as a user's script has.
    script = (
        "import numpy as np, wbc\n"
        "r = wbc.load_robot('panda')\n"
        "c = wbc.UnifiedController(r, wbc.ControllerConfig(method='osqp'))\n"
        "q = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])\n"
        "for k in range(200):\n"
        "    f = np.zeros(6); f[0] = np.sin(0.01 * k)\n"
        "    cs = [wbc.Contact(4, np.array([0.0, 40.0, -10.0]))] if 50 <= k < 100 else []\n"
        "    q = q + 1e-3 * c.step(q, np.zeros(7), ee_force=f, contacts=cs).qdot\n"
        "print('done')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": ":".join(sys.path), "PYTHONUNBUFFERED": unbuffered},
    )
    assert out.stdout == "done\n"
