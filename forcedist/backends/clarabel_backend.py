"""Clarabel called directly on prebuilt sparse matrices (the default backend)."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

from ..conic import ConicProgram
from ..errors import InputError, SolverError
from .base import (
    Backend,
    KeptScaling,
    PersistentSolver,
    RawResult,
    csc_with_values,
    same_structure,
)
from .settings import merged

_STATUS = {
    "Solved": ("optimal", "optimal"),
    "AlmostSolved": ("inaccurate", "optimal"),
    "PrimalInfeasible": ("infeasible", "infeasible"),
    "AlmostPrimalInfeasible": ("inaccurate", "infeasible"),
    "DualInfeasible": ("unbounded", "unbounded"),
    "AlmostDualInfeasible": ("inaccurate", "unbounded"),
}
"""Clarabel's status word -> (RawResult status, what the solver claimed); others (iteration
or time limits, numerical errors) are ``solver_error``."""


def _cones(program: ConicProgram) -> list:
    out: list = []
    last: Any = None
    for c in program.cones:
        if c is last:  # (a cone object repeated, as a program's shared soc cones: its twin)
            out.append(out[-1])
            continue
        last = c
        if c.kind == "zero":
            out.append(clarabel.ZeroConeT(c.dim))
        elif c.kind == "nonneg":
            out.append(clarabel.NonnegativeConeT(c.dim))
        elif c.kind == "soc":
            out.append(clarabel.SecondOrderConeT(c.dim))
        else:
            out.append(clarabel.PowerConeT(c.alpha))
    return out


SETTING_NAMES: tuple[str, ...] = tuple(
    n
    for n in dir(clarabel.DefaultSettings())
    if not n.startswith("_") and not callable(getattr(clarabel.DefaultSettings(), n))
)
"""Every attribute of Clarabel's ``DefaultSettings``: the valid ``solver_options`` names."""

TOLERANCE_KEYS = ("tol_gap_abs", "tol_gap_rel", "tol_feas")


def _defaults(persistent: bool, tolerance: float | None) -> dict[str, Any]:
    """The settings forcedist uses for a program with requested ``tolerance`` (``None``: 1e-10)."""
    gap = 1e-10 if tolerance is None else tolerance
    out: dict[str, Any] = {
        "verbose": False,
        "tol_gap_abs": gap,
        "tol_gap_rel": gap,
        "tol_feas": max(min(gap, 1e-10), 1e-12),
        "max_iter": 200 if tolerance is None else 400,
    }
    if persistent:
        out["presolve_enable"] = False
        out["input_sparse_dropzeros"] = False
    return out


def start_settings(settings: Mapping[str, Any], gap: float) -> dict[str, Any]:
    """``settings`` with the gap and feasibility tolerances loosened to ``gap``.

    The stop of an interior-point start that the caller refines to the exact optimum and
    certifies (docs/design.md §30.7); a tolerance already looser stays.  The iterative
    refinement of each KKT solve is off: it sharpens steps beyond what a start needs.
    """
    out = dict(settings)
    for key in TOLERANCE_KEYS:
        out[key] = max(float(out[key]), gap)
    out["iterative_refinement_enable"] = False
    return out


def merged_settings(
    user: Mapping[str, Any], persistent: bool, tolerance: float | None
) -> dict[str, Any]:
    """The settings of one solve (docs/design.md §Solver settings).

    forcedist's defaults, the user's values over them, and a program's own ``tolerance`` as an
    upper bound of the user's three tolerances.
    """
    base = _defaults(persistent, tolerance)
    own = None if tolerance is None else {k: base[k] for k in TOLERANCE_KEYS}
    out = merged(base, user, own)
    if persistent:  # in-place updates need the stored pattern as it is
        out["presolve_enable"] = False
        out["input_sparse_dropzeros"] = False
    return out


def _settings(
    persistent: bool, tolerance: float | None = None, user: Mapping[str, Any] | None = None
) -> clarabel.DefaultSettings:
    """Clarabel's settings object of :func:`merged_settings`."""
    return _settings_object(merged_settings(user or {}, persistent, tolerance))


def _settings_object(values: Mapping[str, Any]) -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    for key, value in values.items():
        setattr(s, key, value)
    return s


def check_settings(user: Mapping[str, Any]) -> None:
    """Refuse an unknown setting name, or a value of a type Clarabel does not take.

    A known name is a ``DefaultSettings`` attribute; the error is an :class:`InputError`
    naming ``solver_options.<key>``.
    """
    probe = clarabel.DefaultSettings()
    for key, value in user.items():
        if key not in SETTING_NAMES:
            raise InputError(
                f"solver_options.{key}", "is not a Clarabel setting", key, SETTING_NAMES
            )
        try:
            setattr(probe, key, value)
        except (TypeError, ValueError, OverflowError) as err:
            raise InputError(
                f"solver_options.{key}", f"Clarabel refuses the value ({err})", value
            ) from None
        positive = key.startswith("tol_") or key in ("time_limit", "max_iter")
        if positive and not isinstance(value, bool) and not value > 0:
            raise InputError(f"solver_options.{key}", "must be > 0", value)


def _result(solver: clarabel.DefaultSolver | None, start: float, error: str = "") -> RawResult:
    """Solve and map the answer; a foreign exception of the solver is ``solver_error``."""
    if solver is None:
        return RawResult("solver_error", None, float("nan"), time.perf_counter() - start, error)
    try:
        sol = solver.solve()
    except Exception as err:  # the solver's own failure, reported as a status
        return RawResult(
            "solver_error", None, float("nan"), time.perf_counter() - start, _describe(err)
        )
    return _mapped(sol, time.perf_counter() - start)


def _mapped(sol: Any, elapsed: float) -> RawResult:
    """A Clarabel solution ``sol`` that took ``elapsed`` [s], mapped as :func:`_result` does."""
    word = str(sol.status).split(".")[-1]
    status, claimed = _STATUS.get(word, ("solver_error", "solver_error"))
    if claimed != "optimal":
        return RawResult(status, None, float("nan"), elapsed, word, claimed=claimed)
    x = np.asarray(sol.x)
    if not np.isfinite(x).all():
        return RawResult("solver_error", None, float("nan"), elapsed, f"{word} (non-finite x)")
    return RawResult(
        status, x, float(sol.obj_val), elapsed, word, np.asarray(sol.z), claimed=claimed
    )


def _describe(err: BaseException) -> str:
    return f"clarabel raised {type(err).__name__}: {err}"


def _new_solver(
    program: ConicProgram, cones: list, settings: Mapping[str, Any]
) -> tuple[clarabel.DefaultSolver | None, str]:
    """A Clarabel solver for ``program``, or ``None`` and the reason it refused the data.

    Raises
    ------
    SolverError
        ``P`` has entries below its diagonal: the program breaks :class:`ConicProgram`'s
        contract (upper triangle only), and Clarabel would read those entries as well, so
        the answer would belong to another objective (an internal fault, never a status).
    """
    P = program.P
    if P.nnz:
        cols = np.repeat(np.arange(P.shape[1]), np.diff(P.indptr))
        if np.any(P.indices > cols):
            raise SolverError(
                "ConicProgram.P must be upper triangular (np.triu / sp.triu of the Hessian); "
                f"{int(np.count_nonzero(P.indices > cols))} entries lie below the diagonal"
            )
    try:
        return clarabel.DefaultSolver(
            program.P, program.q, program.A, program.b, cones, _settings_object(settings)
        ), ""
    except Exception as err:  # e.g. data Clarabel rejects: a status, not a traceback
        return None, _describe(err)


class ClarabelBackend(Backend):
    """Interior-point conic solver on CSC matrices; takes every cone kind forcedist uses."""

    name = "clarabel"
    requires = "clarabel"

    def check_settings(self) -> None:
        """Refuse unknown Clarabel settings and values of the wrong type (``InputError``)."""
        check_settings(self.settings)

    def tolerance(self, program: ConicProgram) -> float:
        """The smaller of the absolute and relative gap tolerances a solve of ``program`` uses."""
        used = merged_settings(self.settings, False, program.tolerance)
        return float(min(used["tol_gap_abs"], used["tol_gap_rel"]))

    def _solve(self, program: ConicProgram) -> RawResult:
        start = time.perf_counter()
        settings = merged_settings(self.settings, False, program.tolerance)
        self.last_settings = settings
        solver, error = _new_solver(program, _cones(program), settings)
        return _result(solver, start, error)

    def _solve_start(self, program: ConicProgram, gap: float) -> RawResult:
        start = time.perf_counter()
        settings = start_settings(merged_settings(self.settings, False, program.tolerance), gap)
        self.last_settings = settings
        solver, error = _new_solver(program, _cones(program), settings)
        return _result(solver, start, error)

    def start_duals(
        self, program: ConicProgram, kept: KeptScaling, rows: slice, gap: float
    ) -> tuple[np.ndarray | None, float] | RawResult | None:
        """As :meth:`Backend.start_duals`: Clarabel's ``z`` read only on ``rows``.

        The same solve as :meth:`solve_kept` with ``start=gap`` (kept scaling, the loose
        settings of :meth:`_solve_start`); its ``x`` is only tested finite, and ``z[rows]``
        is unscaled as :meth:`~forcedist.scaling.Scaling.unscale` does, entry for entry.
        """
        if not kept.fits(program):
            return None
        sc, scaled = kept.scaled(program)
        start = time.perf_counter()
        settings = start_settings(merged_settings(self.settings, False, scaled.tolerance), gap)
        self.last_settings = settings
        solver, _ = _new_solver(scaled, _cones(scaled), settings)
        if solver is None:
            return None
        try:
            sol = solver.solve()
        except Exception:  # (the general route reports it)
            return None
        elapsed = time.perf_counter() - start
        status, _ = _STATUS.get(str(sol.status).split(".")[-1], ("", ""))
        if status in ("infeasible", "unbounded"):
            return None, elapsed
        if status != "optimal" or not all(map(math.isfinite, sol.x)):
            # reduced accuracy, a failure: solve_kept's result of this very solve (its
            # recovery included), so that the caller neither repeats nor miscounts it
            return self.second_scaling(program, sc.unscale(_mapped(sol, elapsed)), False)
        z = np.array(sol.z[rows], dtype=float)
        y = sc.row[rows] * z / (sc.cost * sc.beta)
        return (y if all(map(math.isfinite, y.tolist())) else None), elapsed

    def _persistent(self, program: ConicProgram) -> PersistentSolver:
        return ClarabelPersistent(program, self.settings)


class ClarabelPersistent(PersistentSolver):
    """Keeps one Clarabel solver; updates data in place when the sparsity is unchanged.

    ``settings`` are the user's (``solver_options``); :attr:`settings_used` is what the
    solver's solves use (after :meth:`loosen`, the looser stop).
    """

    def __init__(self, program: ConicProgram, settings: Mapping[str, Any] | None = None) -> None:
        self._program = program
        self._pending: dict[str, np.ndarray] = {}  # update_values not yet in _program
        self._cones = _cones(program)
        self._full = merged_settings(settings or {}, True, program.tolerance)
        self.settings_used = self._full
        self._solver, self._error = _new_solver(program, self._cones, self.settings_used)

    def loosen(self, gap: float | None) -> None:
        """As :meth:`PersistentSolver.loosen` (Clarabel's settings updated in place)."""
        used = self._full if gap is None else start_settings(self._full, gap)
        if used == self.settings_used:
            return
        self.settings_used = used
        if self._solver is not None:
            try:
                self._solver.update(settings=_settings_object(used))
            except Exception:  # a solver that refuses: made afresh with the new settings
                self._solver, self._error = _new_solver(self.program, self._cones, used)

    @property
    def program(self) -> ConicProgram:  # type: ignore[override]
        """The program as last updated (pending :meth:`update_values` data folded in)."""
        if self._pending:
            p, vals = self._program, self._pending
            self._pending = {}
            self._program = ConicProgram(
                csc_with_values(p.P, vals["P"]) if "P" in vals else p.P,
                vals.get("q", p.q),
                csc_with_values(p.A, vals["A"]) if "A" in vals else p.A,
                vals.get("b", p.b),
                p.cones,
                p.tolerance,
                rows=p.rows,
            )
        return self._program

    def update(self, A=None, b=None, q=None, P=None) -> None:
        """As :meth:`PersistentSolver.update`.

        The data is updated in place when the sparsity is unchanged; otherwise (or after a
        rejected update) a new Clarabel solver is made.
        """
        p = self.program
        new = ConicProgram(
            p.P if P is None else sp.csc_matrix(P),
            p.q if q is None else np.asarray(q, float),
            p.A if A is None else sp.csc_matrix(A),
            p.b if b is None else np.asarray(b, float),
            p.cones,
            p.tolerance,
            rows=p.rows,
        )
        if self._solver is None or not (same_structure(new.A, p.A) and same_structure(new.P, p.P)):
            self._program = new
            self._solver, self._error = _new_solver(new, self._cones, self.settings_used)
            return
        kwargs: dict = {}
        if A is not None:
            kwargs["A"] = new.A.data.copy()
        if P is not None:
            kwargs["P"] = new.P.data.copy()
        if b is not None:
            kwargs["b"] = new.b
        if q is not None:
            kwargs["q"] = new.q
        self._program = new
        if kwargs:
            self._apply(kwargs)

    def _apply(self, kwargs: dict) -> None:
        """Clarabel's in-place update; data it rejects is reported by the next solve."""
        if self._solver is None:
            return
        try:
            self._solver.update(**kwargs)
        except Exception as err:  # e.g. non-finite values
            self._solver, self._error = None, _describe(err)

    def update_values(self, A=None, b=None, q=None, P=None) -> None:
        """As :meth:`PersistentSolver.update_values`.

        The arrays are kept for :attr:`program` without a copy: the caller must not modify them
        afterwards.
        """
        if b is not None and A is None and q is None and P is None and self._solver is not None:
            self._pending["b"] = b  # (a new load alone: the common case; _apply inlined)
            try:
                self._solver.update(b=b)
            except Exception as err:  # e.g. non-finite values
                self._solver, self._error = None, _describe(err)
            return
        kwargs = {}
        if A is not None:
            kwargs["A"] = A
        if b is not None:
            kwargs["b"] = b
        if q is not None:
            kwargs["q"] = q
        if P is not None:
            kwargs["P"] = P
        if kwargs:
            self._pending.update(kwargs)
            if self._solver is None:  # a rejected earlier update: start afresh
                self._solver, self._error = _new_solver(
                    self.program, self._cones, self.settings_used
                )
            else:
                self._apply(kwargs)

    def solve(self) -> RawResult:
        """The answer of the kept Clarabel solver (a status if it refused the data)."""
        return _result(self._solver, time.perf_counter(), self._error)

    def scaled_multipliers(self, rows: slice) -> tuple[list[float] | None, float]:
        """The duals of ``rows`` of a solve (this solver's own units) and its time [s].

        ``None`` unless Clarabel claims an optimum (``Solved`` or ``AlmostSolved``, as
        :func:`_result` maps them); the rest of its answer is not read
        (:meth:`~forcedist.backends.base.PersistentSolver.multipliers`).
        """
        start = time.perf_counter()
        if self._solver is None:
            return None, time.perf_counter() - start
        try:
            sol = self._solver.solve()
        except Exception:  # the solver's own failure: no multipliers (the caller re-solves)
            return None, time.perf_counter() - start
        elapsed = time.perf_counter() - start
        word = str(sol.status).split(".")[-1]
        if _STATUS.get(word, ("", ""))[1] != "optimal":
            return None, elapsed
        return sol.z[rows], elapsed
