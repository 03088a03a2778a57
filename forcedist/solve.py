"""The one entry point: :func:`solve` for every kind of problem (DESIGN §11)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from concurrent.futures import Executor
from typing import Any

import numpy as np

from .backends import Backend, get_backend
from .certificate import closest_balanceable, find_certificate
from .errors import InputError, UnknownNameError
from .layout import Layout
from .objectives import Outcome, get_objective
from .problem import DistributionProblem
from .solution import Solution, contact_metrics

FAMILY_SOLVERS: dict[str, str] = {
    "distribution": "forcedist.solve:solve_distribution",
    "fixture": "forcedist.fixture:solve_fixture",
    "rolling": "forcedist.rolling:solve_rolling",
}
"""Problem ``kind`` -> ``module:function`` that solves it (imported on first use)."""


def _family_solver(kind: str) -> Callable[..., Solution]:
    target = FAMILY_SOLVERS.get(kind)
    if target is None:
        raise UnknownNameError("kind", f"unknown problem kind {kind!r}", kind, list(FAMILY_SOLVERS))
    module, _, func = target.partition(":")
    return getattr(importlib.import_module(module), func)


def solve(
    problem: Any,
    objective: str | None = None,
    cone: str | None = None,
    solver: str | None = None,
    **options: Any,
) -> Solution:
    """Solve any forcedist problem.

    Parameters
    ----------
    problem
        A problem from :func:`forcedist.load_problem` or built in code.
    objective
        Objective name overriding the problem's (distribution problems).
    cone
        ``"exact"`` or ``"pyramid"`` overriding the problem's cone.
    solver
        Backend name (``clarabel`` default, ``cvxpy[:SOLVER]``, ``qpsolvers[:SOLVER]``).
    **options
        Objective options overriding the file's (e.g. ``algorithm="bisection"``).

    Returns
    -------
    Solution
        Never ``None``; a failure is a ``status``.
    """
    kind = getattr(problem, "kind", None)
    if kind is None:
        raise InputError("problem", "is not a forcedist problem", problem)
    return _family_solver(kind)(problem, objective=objective, cone=cone, solver=solver, **options)


def solve_distribution(
    problem: DistributionProblem,
    objective: str | None = None,
    cone: str | None = None,
    solver: str | None = None,
    **options: Any,
) -> Solution:
    """Solve a :class:`~forcedist.problem.DistributionProblem` (see :func:`solve`)."""
    problem = problem.with_objective(objective, **options).with_cone(cone)
    backend = get_backend(solver)
    obj = get_objective(problem.objective.name)
    opts = obj.parse_options(problem.objective.options)
    layout = Layout(problem)
    outcome = obj.run(layout, backend, opts)
    return make_solution(layout, backend, outcome, problem.objective.name)


def make_solution(layout: Layout, backend: Backend, outcome: Outcome, objective: str) -> Solution:
    """Turn an objective's outcome into a :class:`Solution` (metrics, certificate)."""
    n = layout.n
    status = outcome.status
    certificate = None
    if status in ("infeasible", "solver_error") and outcome.x is None:
        certificate = find_certificate(layout, backend, outcome.mu)
        if certificate is not None and certificate.verified:
            status = "infeasible"
            near = closest_balanceable(layout, backend, outcome.mu)
            if near is not None:
                xc, dist = near
                agg = layout.aggregate(xc)
                certificate.closest_wrench = -(layout.G @ xc[: layout.nx])
                certificate.distance = dist
                certificate.closest_forces = agg.forces
        elif status == "infeasible" and certificate is None:
            status = "solver_error"
            outcome.message = "infeasible, but no certificate could be computed"
    nan = np.full(n, np.nan)
    sol = Solution(
        kind="distribution",
        status=status,
        objective=objective,
        contacts=[c.name for c in layout.contacts],
        forces=np.full((n, 3), np.nan),
        moments=np.full((n, 3), np.nan),
        margins=nan.copy(),
        utilization=nan.copy(),
        reference_point=layout.reference_point.copy(),
        solver=getattr(backend, "label", backend.name),
        solve_time_s=outcome.solve_time_s,
        certificate=certificate if status == "infeasible" else None,
        cone=layout.cone.describe(),
        message=outcome.message,
        info={"solves": outcome.solves, "layout": layout},
    )
    for key in ("margin_level", "mu_required"):
        if key in outcome.values:
            setattr(sol, key, outcome.values[key])
    for key, value in outcome.values.items():
        if key not in ("margin_level", "mu_required", "extra"):
            sol.info[key] = value
    sol.extra.update(outcome.values.get("extra", {}))  # objective results for the JSON
    if status == "optimal" and outcome.x is not None:
        x = outcome.x[: layout.nx]
        agg = layout.aggregate(x)
        metrics = contact_metrics(layout.contacts, agg.forces, agg.moments)
        sol.forces, sol.moments = agg.forces, agg.moments
        sol.margins, sol.utilization = metrics.margins, metrics.utilization
        sol.residual = layout.residual(x)
        sol.info["x"] = x
        sol.info["metrics"] = metrics
        sol.extra.update(_contact_extras(layout, agg.forces, agg.moments))
    annotate = getattr(layout.problem.robot, "annotate", None)
    if callable(annotate):
        annotate(sol, layout)  # robot stances add joint_names and torques (DESIGN §7)
    return sol


def _contact_extras(layout: Layout, forces: np.ndarray, moments: np.ndarray) -> dict[str, Any]:
    """Soft-finger torsion and surface aggregates (centre of pressure, yaw) for the JSON."""
    out: dict[str, Any] = {}
    torsion = {}
    surfaces = {}
    for i, c in enumerate(layout.contacts):
        n = c.normal
        if c.type == "soft_finger":
            torsion[c.name] = float(moments[i] @ n)
        elif c.type == "surface":
            fn = float(forces[i] @ n)
            M = moments[i]
            cop = c.position + np.cross(n, M) / fn if fn > 1e-12 else np.full(3, np.nan)
            yaw = float(n @ (M - np.cross(cop - c.position, forces[i]))) if fn > 1e-12 else np.nan
            surfaces[c.name] = {"force": forces[i], "cop": cop, "yaw_moment": yaw}
    if torsion:
        out["torsion_moments"] = torsion
    if surfaces:
        out["surfaces"] = surfaces
    return out


def solve_many(
    problems: Iterable[Any], executor: Executor | None = None, **kwargs: Any
) -> list[Solution]:
    """Solve many problems, optionally on any :class:`concurrent.futures.Executor`.

    A Dask or Ray executor scales this out; results keep the input order.
    """
    items = list(problems)
    if executor is None:
        return [solve(p, **kwargs) for p in items]
    futures = [executor.submit(solve, p, **kwargs) for p in items]
    return [f.result() for f in futures]
