"""cvxpy, with any conic solver it has installed (``cvxpy`` or ``cvxpy:SCS`` ...)."""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..conic import ConicProgram
from ..errors import UnknownNameError
from .base import Backend, RawResult

_STATUS = {
    cp.OPTIMAL: "optimal",
    cp.OPTIMAL_INACCURATE: "optimal",
    cp.INFEASIBLE: "infeasible",
    cp.INFEASIBLE_INACCURATE: "infeasible",
    cp.UNBOUNDED: "unbounded",
    cp.UNBOUNDED_INACCURATE: "unbounded",
}


_TIGHT = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "SCS": {"eps": 1e-9, "max_iters": 200000},
    "ECOS": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
}
"""Tolerances comparable to the direct Clarabel backend's, per cvxpy solver."""


class CvxpyBackend(Backend):
    """States the program with cvxpy atoms and hands it to one of cvxpy's solvers.

    The option names the cvxpy solver (default: CLARABEL if installed, else the first
    installed conic solver).
    """

    name = "cvxpy"
    requires = "cvxpy"

    def __init__(self, option: str | None = None) -> None:
        super().__init__(option)
        installed = cp.installed_solvers()
        if option is not None and option.upper() not in installed:
            raise UnknownNameError("solver", f"cvxpy solver {option!r} is not installed",
                                   option, [f"cvxpy:{s}" for s in installed])
        if option is None:
            preferred = [s for s in ("CLARABEL", "ECOS", "SCS") if s in installed]
            self._solver = preferred[0] if preferred else installed[0]
        else:
            self._solver = option.upper()

    def solve(self, program: ConicProgram) -> RawResult:
        x = cp.Variable(program.num_vars)
        s = program.b - program.A @ x
        cons = []
        row = 0
        for c in program.cones:
            part = s[row : row + c.dim]
            if c.kind == "zero":
                cons.append(part == 0)
            elif c.kind == "nonneg":
                cons.append(part >= 0)
            elif c.kind == "soc":
                cons.append(cp.SOC(part[0], part[1:]))
            else:
                cons.append(cp.PowCone3D(part[0], part[1], part[2], c.alpha))
            row += c.dim
        P = program.P
        if P.nnz:
            full = (P + P.T - sp.diags(P.diagonal())).tocsc()
            obj = 0.5 * cp.quad_form(x, cp.psd_wrap(full)) + program.q @ x
        else:
            obj = program.q @ x
        prob = cp.Problem(cp.Minimize(obj), cons)
        start = time.perf_counter()
        try:
            opts = dict(_TIGHT.get(self._solver, {}))
            if program.tolerance is not None and self._solver == "CLARABEL":
                opts.update(tol_gap_abs=program.tolerance, tol_gap_rel=program.tolerance,
                            tol_feas=max(min(program.tolerance, 1e-10), 1e-12))
            prob.solve(solver=self._solver, **opts)
        except cp.error.SolverError as err:
            return RawResult("solver_error", None, float("nan"),
                             time.perf_counter() - start, str(err))
        elapsed = time.perf_counter() - start
        status = _STATUS.get(prob.status, "solver_error")
        xv = np.asarray(x.value) if status == "optimal" and x.value is not None else None
        if status == "optimal" and xv is None:
            status = "solver_error"
        val = float(prob.value) if status == "optimal" else float("nan")
        return RawResult(status, xv, val, elapsed, str(prob.status))

    @property
    def label(self) -> str:
        return f"cvxpy:{self._solver}"
