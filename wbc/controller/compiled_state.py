"""The one-call tick's state, moved between the Python objects and the core.

While the core runs ticks it owns the EE admittance and anti-windup state and the one steady
contact's state (``_wbc_core.Tick.state``, one flat vector; its layout is in
``src/wbc_core/tick.cpp``). :func:`state_vector` reads it from the :class:`EEAdmittance`, the
controller and the contact set before the core's first tick; :func:`restore_state` writes the
core's back into them before the Python tick runs (a decline, a reset, a live config change).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbc.controller.compiled_contact import contact_vector, restore_contact


def state_vector(controller: Any, m: int, n: int, k: int) -> np.ndarray:
    """The core's state vector from the Python objects (``m`` axes, ``n`` joints, ``k``
    contact axes)."""
    ee = controller._ee
    zeros = np.zeros(m)
    shown, tank = ee._shown, ee._tank
    previous = None if shown is None else shown._previous
    last, windup = controller._last_command, controller._windup
    parts = [
        ee._velocity,
        ee._position,
        ee._rate.rate,
        ee._rate._previous,
        ee._human.estimate,
        ee._human._P,
        ee._human._prev_p,
        ee._human._prev_f,
        zeros if shown is None else shown.held,
        zeros if previous is None else previous[0],
        zeros if previous is None else previous[1],
        zeros if shown is None else shown._informative.astype(float),
        ee._tank_stiffness.assumed,
        ee._previous_damping,
        ee._sent,
        ee._c_vi,
        zeros if windup is None else windup[0],
        zeros if windup is None else windup[1],
        np.zeros(n) if last is None else last,
        [
            float(ee._rate._primed),
            float(ee._human._primed),
            float(previous is not None),
            0.0 if tank is None else float(tank.energy),
            float(last is not None),
            float(windup is not None),
        ],
        contact_vector(controller, k),
    ]
    return np.concatenate([np.asarray(x, dtype=float) for x in parts])


def restore_state(controller: Any, state: np.ndarray, m: int, n: int, k: int) -> None:
    """Write the core's state vector back into the Python objects."""
    v = [state[i * m : (i + 1) * m].copy() for i in range(18)]
    last = state[18 * m : 18 * m + n].copy()
    flags = state[18 * m + n :]
    ee = controller._ee
    ee._velocity, ee._position = v[0], v[1]
    ee._rate.restore((v[2], v[3], bool(flags[0])))
    ee._human.restore((v[4], v[5], v[6], v[7], bool(flags[1])))
    if ee._shown is not None:
        previous = (v[9], v[10]) if flags[2] else None
        ee._shown.restore((v[8], previous, v[11] != 0.0))
    if ee._tank is not None:
        ee._tank.restore(float(flags[3]))
        ee._tank_stiffness.assumed = v[12]
    ee._previous_damping, ee._sent = v[13], v[14]
    ee._c_vi[:] = v[15]
    ee._critical_key = None
    ee._saved = ee.snapshot()
    controller._last_command = last if flags[4] else None
    controller._windup = (v[16], v[17]) if flags[5] else None
    restore_contact(controller, flags[6:], k)
