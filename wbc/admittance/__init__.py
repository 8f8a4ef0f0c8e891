"""Admittance laws of the three modes: discretisation, cooperative, autonomous, contact."""

from wbc.admittance.autonomous import (
    AxisGroup,
    VariableStiffness,
    orientation_error,
    reference_damping,
    stiffness_cap,
    variable_stiffness,
)
from wbc.admittance.contact import ContactAdmittance
from wbc.admittance.cooperative import (
    ForceRateFilter,
    HumanStiffnessEstimator,
    diagonal_switch_index,
    intention_damping,
    lu_pivot_indices,
    switch_index,
)
from wbc.admittance.discrete import (
    euler_coefficients,
    spring_euler_coefficients,
    spring_zoh_coefficients,
    zoh_coefficients,
)
from wbc.admittance.stability import StabilityDampingTable, critical_damping, loop_matrix

__all__ = [
    "AxisGroup",
    "ContactAdmittance",
    "ForceRateFilter",
    "HumanStiffnessEstimator",
    "StabilityDampingTable",
    "VariableStiffness",
    "critical_damping",
    "diagonal_switch_index",
    "euler_coefficients",
    "intention_damping",
    "loop_matrix",
    "lu_pivot_indices",
    "orientation_error",
    "reference_damping",
    "spring_euler_coefficients",
    "spring_zoh_coefficients",
    "stiffness_cap",
    "switch_index",
    "variable_stiffness",
    "zoh_coefficients",
]
