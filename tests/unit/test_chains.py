"""The reduction to the chains base → EE and base → contact links is exact for kinematics.

At any configuration, every column of ``J`` and of a contact's ``J*`` outside
:func:`wbc.chains.chain_columns` is exactly zero (not round-off), on the serial arms and the
44-DOF Talos. The ``kkt`` solve on the reduced columns, padded with zeros, is then the full
solve's minimiser (``ε > 0``, no bound acting).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.chains import chain_columns
from wbc.solvers.kkt import solve_constrained_lsq

ROBOTS = ("planar4", "ur5", "panda", "talos")


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


def test_talos_arm_chain_is_small() -> None:
    robot = _robot("talos")
    ee_only = chain_columns(robot)
    assert 0 < ee_only.size < robot.nv // 3
    assert set(ee_only) <= set(chain_columns(robot, [robot.nv]))


@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    fractions=st.lists(st.floats(0.0, 1.0), min_size=44, max_size=44),
    pick=st.integers(0, 10_000),
    offset=st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3),
)
def test_kinematics_vanish_outside_the_chains(
    name: str, fractions: list[float], pick: int, offset: list[float]
) -> None:
    robot = _robot(name)
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = lower + np.asarray(fractions[: robot.nv]) * (upper - lower)
    link = 1 + pick % robot.nv
    columns = chain_columns(robot, [link])
    outside = np.setdiff1d(np.arange(robot.nv), columns)
    robot.update(q)
    J = robot.ee_jacobian()
    point = robot.equivalent_point(link) + np.asarray(offset)
    J_star = robot.point_jacobian(link, point)
    assert np.all(J[:, outside] == 0.0)
    assert np.all(J_star[:, outside] == 0.0)
    # The kkt minimiser of the reduced problem, padded with zeros, is the full one.
    rng = np.random.default_rng(pick)
    S = J_star[: min(3, J_star.shape[0])]  # the linear rows: the contact space
    v_task, v_contact = rng.normal(size=J.shape[0]), rng.normal(size=S.shape[0])
    full = solve_constrained_lsq(J, v_task, S, v_contact, 1e-4)
    reduced = np.zeros(robot.nv)
    reduced[columns] = solve_constrained_lsq(J[:, columns], v_task, S[:, columns], v_contact, 1e-4)
    scale = max(1.0, float(np.abs(full).max()))
    assert np.abs(reduced - full).max() <= 1e-9 * scale
    assert np.abs(full[outside]).max(initial=0.0) <= 1e-9 * scale
