"""What the one-call tick takes from a controller: whether its config is covered, and its
constants (``_wbc_core.Tick``'s parameters, docs/compiled_core.md).

:func:`config_decline` names the first feature of a config the compiled tick does not run;
:func:`tick_params` reads the constants from the controller's built parts (the EE
admittance's laws, the frontier tables, the bounds, the solver's options), so that the core
runs on exactly the numbers the Python tick uses.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Solver options the one-call tick reads from the built solver itself.
SUPPORTED_OPTIONS = frozenset({"adaptive_damping", "rcond", "constraint_tol"})
#: The methods the one-call tick runs, by ``TickMethod`` (``src/wbc_core/qp_proxsuite.hpp``).
METHODS = {"kkt": 0, "proxsuite": 1, "osqp": 2}
#: ProxSuite's settings the core sets (the rest keep ProxQP's defaults, as in Python), and the
#: time budget (read from the built solver); any other option declines.
PROXSUITE_OPTIONS = frozenset(
    {"eps_abs", "eps_rel", "eps_primal_inf", "eps_dual_inf", "max_iter", "max_iter_in"}
)
QP_OPTIONS = {"proxsuite": PROXSUITE_OPTIONS | {"time_budget", "verbose", "initial_guess"}}

#: The one-call tick solves on the chains to the EE and the contact link where that is exact
#: (src/wbc_core/chains.hpp; docs/compiled_core.md, "The chain reduction"), whatever
#: ``ControllerConfig.chain_reduction`` says (that field selects the Python tick's own
#: reduction). Tests set it to False to compare with the core's full solve.
CORE_CHAINS = True


def config_decline(controller: Any, solver_given: bool) -> str | None:
    """The first feature of the controller's config the compiled tick does not run."""
    cfg = controller.config
    if cfg.method not in METHODS:
        return f"method {cfg.method}"
    if cfg.power_force_limiting is not None:
        return "power-and-force limiting"
    if solver_given:
        return "a given solver"
    if cfg.contact_safety.task_scale_rise_time > 0.0:  # the governor's state is Python's
        return "task scale rise bound"
    if cfg.cooperative.stiffness_confidence is not None:  # the bound reads the RLS covariance
        return "k_h confidence bound"
    # OSQP runs as the Python solver's own live OSQP (wbc/controller/compiled_qp.py): every
    # setting it validated applies as it does in Python.
    qp_options = set(cfg.solver_options) if cfg.method == "osqp" else set()
    unknown = sorted(
        set(cfg.solver_options) - SUPPORTED_OPTIONS - QP_OPTIONS.get(cfg.method, qp_options)
    )
    if unknown:
        return f"solver option {unknown[0]}"
    if cfg.method == "proxsuite":
        return _proxsuite_decline(controller.solver.settings)
    return None


def _proxsuite_decline(settings: dict[str, Any]) -> str | None:
    """A ProxSuite setting the core does not set as Python does (``None``: all of them)."""
    from proxsuite import proxqp  # only where the method is ProxSuite (the ``qp`` extra)

    if settings.get("verbose"):
        return "solver option verbose"
    if settings.get("initial_guess") != proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT:
        return "solver option initial_guess"
    return None


def qp_params(controller: Any) -> dict[str, Any]:
    """The QP method's constants of ``_wbc_core.Tick`` (none for ``kkt``): ProxSuite's
    settings as the Python solver sets them, and whether its time budget chunks the solve."""
    method = controller.config.method
    if method == "kkt":
        return {}
    if method == "osqp":  # the attempt is Python's OSQP (CompiledTick sets it): no settings
        return {
            "method": METHODS[method],
            **dict.fromkeys(("eps_abs", "eps_rel", "eps_primal_inf", "eps_dual_inf"), 0.0),
            "max_iter": 0,
            "max_iter_in": 0,
            "chunked": False,
        }
    solver = controller.solver
    settings = solver.settings
    return {
        "method": METHODS[method],
        "eps_abs": float(settings["eps_abs"]),
        "eps_rel": float(settings["eps_rel"]),
        "eps_primal_inf": float(settings["eps_primal_inf"]),
        "eps_dual_inf": float(settings["eps_dual_inf"]),
        "max_iter": int(settings["max_iter"]),
        "max_iter_in": int(settings.get("max_iter_in", PROXQP_MAX_ITER_IN)),
        "chunked": solver.time_budget is not None,
    }


#: ProxQP's default ``max_iter_in`` (``Settings`` of proxsuite 0.8.0), where not given.
PROXQP_MAX_ITER_IN = 1500


def tick_params(controller: Any, windup_tolerance: float) -> dict[str, Any]:
    """The constants of ``_wbc_core.Tick`` for ``controller`` (read from its built parts)."""
    robot, ee, cfg = controller.robot, controller._ee, controller.config
    p = ee.parameters
    m = p.mass.size
    bounds = controller._bounds
    solver = controller.solver
    adaptive = solver.adaptive_damping
    enabled = adaptive is not None and adaptive.enabled
    shown, tank = ee._shown, ee._tank
    zeros = np.zeros(m)
    return {
        "ee_frame": int(robot._ee_frame_id),
        "rows": [int(a) for a in robot._axes],
        "held": list(controller._held_list),
        "planar": robot.kind == "planar",
        "period": float(p.period),
        "mass": p.mass,
        "nominal_damping": p.nominal_damping,
        "intention_gain": p.intention_gain,
        "min_damping": p.min_damping,
        "max_damping": p.max_damping,
        "stiffness_min": ee._human._lower,
        "stiffness_max": ee._human._upper,
        "stiffness_initial": ee._human._initial,
        "group_axes": [[int(i) for i in g.axes] for g in p.groups],
        "stiffness_cap": ee._stiffness.cap,
        "stiffness_numerator": ee._stiffness._numerator,
        "zeta": float(ee._stiffness.zeta),
        "euler": bool(p.euler),
        "rate_beta": float(ee._rate._beta),
        "forgetting": float(ee._human._lambda),
        "covariance_limit": float(ee._human._p_max),
        "has_max_rise": ee._human._max_rise is not None,
        "max_rise": float(ee._human._max_rise or 0.0),
        "stability": bool(p.stability),
        "stability_margin": float(p.stability_margin),
        "per_axis_switch": bool(p.per_axis_switch),
        "tables": [
            ([int(i) for i in axes], table.log_stiffness, table.log_damping)
            for axes, table in ee._tables
        ],
        "has_shown": shown is not None,
        "shown_resolution": zeros if shown is None else shown._resolution,
        "shown_ceiling": zeros if shown is None else shown._ceiling,
        "shown_release": 0.0 if shown is None else float(shown._release),
        "has_tank": tank is not None,
        "tank_capacity": 0.0 if tank is None else float(tank.capacity),
        "tank_refill": 0.0 if tank is None else float(tank.refill),
        "tank_ceiling": np.broadcast_to(ee._tank_stiffness._ceiling, (m,)).astype(float),
        "tank_release": float(ee._tank_stiffness._release),
        "has_resume_gap": p.resume_gap is not None,
        "resume_gap": float(p.resume_gap or 0.0),
        "force_limit": float(cfg.contact_safety.force_limit),
        "joint_limits": bool(cfg.joint_limits),
        "vel_lo": bounds._vel_lo,
        "vel_hi": bounds._vel_hi,
        "pos_lo": bounds._pos_lo,
        "pos_hi": bounds._pos_hi,
        "recovery": float(bounds._recovery),
        "regularization": float(controller._solve_settings.regularization),
        "rcond": float(solver.rcond),
        "damping_threshold": float(adaptive.threshold) if enabled else 0.0,
        "damping_max": float(adaptive.max_damping) if enabled else 0.0,
        "windup_tolerance": float(windup_tolerance),
        "contact_index": [int(a) for a in controller._contact_set._axes],
        "constraint_tol": float(solver.constraint_tol),
        # The QP methods solve the whole problem, as Python's (no reduction for a QP).
        "chains": CORE_CHAINS and controller.config.method == "kkt",
    } | qp_params(controller)
