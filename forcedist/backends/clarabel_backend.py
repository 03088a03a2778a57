"""Clarabel called directly on prebuilt sparse matrices (the default backend)."""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from ..conic import ConicProgram
from .base import Backend, PersistentSolver, RawResult

_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded",
}


def _cones(program: ConicProgram) -> list:
    out = []
    for c in program.cones:
        if c.kind == "zero":
            out.append(clarabel.ZeroConeT(c.dim))
        elif c.kind == "nonneg":
            out.append(clarabel.NonnegativeConeT(c.dim))
        elif c.kind == "soc":
            out.append(clarabel.SecondOrderConeT(c.dim))
        else:
            out.append(clarabel.PowerConeT(c.alpha))
    return out


def _settings(persistent: bool, tolerance: float | None = None) -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    gap = 1e-10 if tolerance is None else tolerance
    s.tol_gap_abs = gap
    s.tol_gap_rel = gap
    s.tol_feas = max(min(gap, 1e-10), 1e-12)
    s.max_iter = 200 if tolerance is None else 400
    if persistent:
        s.presolve_enable = False
        s.input_sparse_dropzeros = False
    return s


def _result(solver: clarabel.DefaultSolver, start: float) -> RawResult:
    sol = solver.solve()
    elapsed = time.perf_counter() - start
    word = str(sol.status).split(".")[-1]
    status = _STATUS.get(word, "solver_error")
    x = np.asarray(sol.x) if status == "optimal" else None
    obj = float(sol.obj_val) if status == "optimal" else float("nan")
    return RawResult(status, x, obj, elapsed, word)


class ClarabelBackend(Backend):
    """Interior-point conic solver on CSC matrices; takes every cone kind forcedist uses."""

    name = "clarabel"
    requires = "clarabel"

    def solve(self, program: ConicProgram) -> RawResult:
        start = time.perf_counter()
        solver = clarabel.DefaultSolver(
            program.P, program.q, program.A, program.b, _cones(program),
            _settings(False, program.tolerance),
        )
        return _result(solver, start)

    def persistent(self, program: ConicProgram) -> PersistentSolver:
        return ClarabelPersistent(program)


class ClarabelPersistent(PersistentSolver):
    """Keeps one Clarabel solver; updates data in place when the sparsity is unchanged."""

    def __init__(self, program: ConicProgram) -> None:
        self.program = program
        self._cones = _cones(program)
        self._solver = clarabel.DefaultSolver(
            program.P, program.q, program.A, program.b, self._cones, _settings(True)
        )

    def update(self, A=None, b=None, q=None) -> None:  # type: ignore[no-untyped-def]
        p = self.program
        kwargs: dict = {}
        if A is not None:
            A = sp.csc_matrix(A)
            same = (
                A.shape == p.A.shape
                and np.array_equal(A.indptr, p.A.indptr)
                and np.array_equal(A.indices, p.A.indices)
            )
            if not same:
                self.program = ConicProgram(p.P, p.q if q is None else q, A,
                                            p.b if b is None else b, p.cones)
                self._solver = clarabel.DefaultSolver(
                    self.program.P, self.program.q, A, self.program.b, self._cones,
                    _settings(True),
                )
                return
            kwargs["A"] = A.data.copy()
            p = ConicProgram(p.P, p.q, A, p.b, p.cones)
        if b is not None:
            kwargs["b"] = np.asarray(b, dtype=float)
            p = ConicProgram(p.P, p.q, p.A, kwargs["b"], p.cones)
        if q is not None:
            kwargs["q"] = np.asarray(q, dtype=float)
            p = ConicProgram(p.P, kwargs["q"], p.A, p.b, p.cones)
        self.program = p
        if kwargs:
            self._solver.update(**kwargs)

    def solve(self) -> RawResult:
        return _result(self._solver, time.perf_counter())
