"""What every solver backend implements, and the raw result it returns."""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from ..conic import ConicProgram
from ..errors import UnsupportedProblemError
from ..polish import objective, polish
from ..scaling import Scaling, entry_columns
from .settings import solver_options


@dataclass
class RawResult:
    """A backend's answer to one :class:`~forcedist.conic.ConicProgram`.

    Attributes
    ----------
    status
        ``optimal``, ``inaccurate`` (the solver's own reduced-accuracy answer; see
        ``claimed``), ``infeasible`` (primal infeasible), ``unbounded`` (dual infeasible)
        or ``solver_error``.
    x
        Primal solution, shape ``(nv,)``, or ``None`` unless ``optimal``.
    objective
        ``½ xᵀPx + qᵀx`` at ``x`` (nan when not optimal).
    solve_time_s
        Time the backend spent [s].
    message
        The solver's own status word.
    z
        Dual variables of the cone rows, shape ``(m,)`` (``Pᵀx + q + Aᵀz = 0``,
        ``z ∈ K*``), or ``None`` (not optimal, or a backend that does not return them).
    claimed
        With status ``inaccurate``: what the solver claimed at reduced accuracy
        (``optimal``, ``infeasible`` or ``unbounded``); else equal to ``status``.
    """

    status: str
    x: np.ndarray | None
    objective: float
    solve_time_s: float
    message: str = ""
    z: np.ndarray | None = None
    claimed: str = ""

    def __post_init__(self) -> None:
        if not self.claimed:
            self.claimed = self.status


if TYPE_CHECKING:

    class SolvedResult(RawResult):
        """A :class:`RawResult` that carries a point ``x``, for the type checker.

        What a ``TypeGuard`` such as :func:`forcedist.distribution.objective.solved` narrows to.
        """

        x: np.ndarray


class Backend(abc.ABC):
    """One solver route.  Subclasses set ``name`` and ``requires`` (the pip package).

    Parameters
    ----------
    option
        The inner solver after the colon (``cvxpy:SCS``), or ``None``.
    settings
        The user's solver settings (``solver_options``, docs/design.md §Solver settings),
        passed to the solver on every solve of this backend; checked here
        (:func:`~forcedist.backends.settings.solver_options`) and by :meth:`check_settings`.

    Attributes
    ----------
    settings
        The user's settings, a plain dict.
    last_settings
        What the last solve passed to its solver (defaults, user settings and the
        program's own tolerance merged), or ``None`` before the first solve.
    """

    name: str = ""
    requires: str = ""
    supports_cones: tuple[str, ...] = ("zero", "nonneg", "soc", "pow3")

    def __init__(
        self, option: str | None = None, settings: Mapping[str, Any] | None = None
    ) -> None:
        self.option = option
        self.settings = solver_options("solver_options", settings)
        self.last_settings: dict[str, Any] | None = None

    def check_settings(self) -> None:
        """Refuse settings this backend knows to be wrong.

        The error is an :class:`InputError` naming ``solver_options.<key>``; the default knows
        none, and a setting the solver itself refuses at solve time is a ``solver_error`` status.
        """
        return None

    def tolerance(self, program: ConicProgram) -> float | None:
        """The relative gap tolerance a solve of ``program`` asks for, or ``None``.

        ``None`` where this backend maps no tolerance (the gate's tighter re-solve starts from
        it).
        """
        return None

    @property
    def label(self) -> str:
        """Name as reported in a Solution, e.g. ``cvxpy:SCS``."""
        return self.name if self.option is None else f"{self.name}:{self.option}"

    def accepts(self, program: ConicProgram) -> str | None:
        """``None`` if this backend can solve ``program``, else the reason it cannot."""
        bad = sorted({c.kind for c in program.cones} - set(self.supports_cones))
        if bad:
            takes = ", ".join(self.supports_cones)
            return f"it has {', '.join(bad)} cones; this backend takes {takes}"
        return None

    def check(self, program: ConicProgram) -> None:
        """Refuse a ``program`` this backend cannot take (its cones and objective).

        Raises :class:`~forcedist.errors.UnsupportedProblemError`; called before every solve.
        """
        reason = self.accepts(program)
        if reason is not None:
            conic = any(c.kind in ("soc", "pow3") for c in program.cones)
            hint = " (use --cone pyramid or another solver)" if conic else " (use another solver)"
            raise UnsupportedProblemError(self.label, reason + hint)

    def solve(self, program: ConicProgram) -> RawResult:
        """Solve ``program``, equilibrated first (:mod:`forcedist.scaling`).

        The result is in ``program``'s own units.  Never raises for a solver-side failure (a
        status instead); raises for a program this backend cannot take.
        """
        self.check(program)
        return self.second_scaling(program, self._solve_scaled(program, Scaling.of(program)))

    def solve_kept(
        self,
        program: ConicProgram,
        kept: KeptScaling,
        polish: bool = True,
        start: float | None = None,
    ) -> RawResult:
        """:meth:`solve` of a ``program`` that differs from ``kept``'s only in ``b`` and ``q``.

        The equilibration and the scaled matrices are ``kept``'s (:meth:`KeptScaling.scaled`,
        as a persistent solver keeps them); a fresh solve otherwise.  The caller has
        :meth:`check` ed the program's structure.  ``polish``: whether a claimed optimum
        gets the active-set polish (:func:`refined`; a caller that refines it otherwise
        turns it off).  ``start``: a looser stop (:meth:`_solve_start`) for a caller that
        refines the answer to the exact optimum and certifies it (docs/design.md §30.7).
        """
        if not kept.fits(program):
            if polish:
                return self.solve(program)
            return self.second_scaling(
                program, self._solve_scaled(program, Scaling.of(program), False), False
            )
        sc, scaled = kept.scaled(program)
        inner = self._solve(scaled) if start is None else self._solve_start(scaled, start)
        raw = sc.unscale(refined(scaled, inner) if polish else inner)
        return self.second_scaling(program, raw, polish)

    def start_duals(
        self, program: ConicProgram, kept: KeptScaling, rows: slice, gap: float
    ) -> tuple[np.ndarray | None, float] | RawResult | None:
        """The duals of ``rows`` of :meth:`solve_kept` ``(program, kept, False, gap)``, lean.

        For a caller that refines the answer from those multipliers alone (docs/design.md
        §30.7): ``(z[rows], time [s])`` in ``program``'s units when the solver claims a
        full-accuracy optimum with finite ``x`` and ``z[rows]``, ``(None, time)`` when it
        claims infeasibility or unboundedness, the :class:`RawResult` that
        :meth:`solve_kept` would return when the solve ended otherwise (reduced accuracy, a
        failure: the caller takes it as that call's, the solve not repeated), and ``None``
        where this backend has no such route (the caller then takes :meth:`solve_kept`).
        """
        return None

    def _solve_scaled(
        self, program: ConicProgram, scaling: Scaling, polish: bool = True
    ) -> RawResult:
        """Solve ``program`` under ``scaling``, polish (unless not), and map the answer back."""
        scaled = scaling.apply(program)
        raw = self._solve(scaled)
        return scaling.unscale(refined(scaled, raw) if polish else raw)

    def second_scaling(
        self, program: ConicProgram, raw: RawResult, polish: bool = True
    ) -> RawResult:
        """``raw``, or the answer of ``program`` under the uniform scaling if that is better.

        ``raw`` is a reduced-accuracy answer or a failure (``solver_error``: e.g. Clarabel's
        ``NumericalError`` or ``MaxIterations``) of the Ruiz-equilibrated ``program``; the
        answer of the same program under :meth:`~forcedist.scaling.Scaling.uniform` replaces
        it when that one reaches full accuracy, or, after a failure, makes any claim at all
        (still checked by the gate).  A full-accuracy ``raw`` is returned as it is.
        ``polish``: whether the second answer gets the active-set polish (:func:`refined`).
        """
        if raw.status not in ("inaccurate", "solver_error"):
            return raw
        again = self._solve_scaled(program, Scaling.uniform(program), polish)
        better = ("optimal", "infeasible", "unbounded")
        if again.status in better or (raw.status == "solver_error" and again.claimed in better):
            again.solve_time_s += raw.solve_time_s
            return again
        return raw

    @abc.abstractmethod
    def _solve(self, program: ConicProgram) -> RawResult:
        """Solve an already equilibrated ``program`` (what each backend module implements)."""

    def _solve_start(self, program: ConicProgram, gap: float) -> RawResult:
        """:meth:`_solve` stopped at the looser tolerance ``gap`` where the backend maps one.

        The start of a refinement that reaches and certifies the exact optimum itself
        (docs/design.md §30.7); the default solves at the backend's own tolerances.
        """
        return self._solve(program)

    def persistent(self, program: ConicProgram) -> PersistentSolver:
        """A solver object that keeps the program's structure (and its scaling) for re-solves."""
        self.check(program)
        return ScaledPersistent(self, program)

    def _persistent(self, program: ConicProgram) -> PersistentSolver:
        """The backend's own persistent solver of an equilibrated program."""
        return RebuildingSolver(self, program)


class KeptScaling:
    """The equilibration of one program structure, for programs that differ in ``b``, ``q``.

    ``D`` and ``E`` depend on ``A`` and ``P`` alone; a new right-hand side refreshes ``β``
    and ``c`` (:meth:`~forcedist.scaling.Scaling.with_rhs`, ``c β²`` kept), so the scaled
    ``A`` and ``P`` are the same matrices every time (and so is the polish's kernel,
    :class:`~forcedist.polish.PolishKernel`).  Used by one-shot solves of problems whose
    structure is kept (docs/design.md §30).
    """

    def __init__(self, program: ConicProgram, uniform: bool = False) -> None:
        self.A, self.P, self.cones = program.A, program.P, program.cones
        self.scaling = Scaling.uniform(program) if uniform else Scaling.of(program)
        self.program = self.scaling.apply(program)

    def fits(self, program: ConicProgram) -> bool:
        """Whether ``program`` has ``kept``'s matrices and cones (the same objects)."""
        return program.A is self.A and program.P is self.P and program.cones is self.cones

    def scaled(self, program: ConicProgram) -> tuple[Scaling, ConicProgram]:
        """The scaling of ``program`` and the scaled program (kept ``A`` and ``P``)."""
        sc = self.scaling.with_rhs(program)
        k = self.program
        return sc, ConicProgram(
            k.P, sc.q(program.q), k.A, sc.b(program.b), k.cones, k.tolerance, 1.0, k.rows
        )


class PersistentSolver:
    """Re-solves a program whose ``P``, ``q``, ``A``, ``b`` values change but not its structure.

    Attributes
    ----------
    program
        The program as last updated.
    polish
        Whether claimed optima get the active-set polish of :func:`refined` (default
        ``True``; a caller that checks every answer itself, such as the margin's level
        trials, may turn it off).
    """

    program: ConicProgram
    polish: bool = True

    def loosen(self, gap: float | None) -> None:
        """Stop later solves at the looser tolerance ``gap`` (``None``: the usual ones again).

        For a caller that refines every answer to the exact optimum and certifies it
        (docs/design.md §30.7); the default (a backend that maps no tolerance) ignores it.
        """
        return None

    def update(
        self,
        A: object | None = None,
        b: np.ndarray | None = None,
        q: np.ndarray | None = None,
        P: object | None = None,
    ) -> None:
        """New data; ``A`` and ``P`` as matrices (a new sparsity is allowed)."""
        raise NotImplementedError

    def update_values(
        self,
        A: np.ndarray | None = None,
        b: np.ndarray | None = None,
        q: np.ndarray | None = None,
        P: np.ndarray | None = None,
    ) -> None:
        """New data with ``A`` and ``P`` given as the values of their stored nonzeros.

        The values are in the CSC order of the program the solver was made with (``P`` upper
        triangular): the structure is not checked, so re-solves in a loop pay no conversion.
        """
        p = self.program
        self.update(
            A=None if A is None else csc_with_values(p.A, A),
            b=b,
            q=q,
            P=None if P is None else csc_with_values(p.P, P),
        )

    def solve(self) -> RawResult:
        """The answer (:class:`RawResult`) of :attr:`program` as last updated."""
        raise NotImplementedError

    def multipliers(self, rows: slice) -> tuple[np.ndarray | None, float]:
        """The duals ``z`` of ``rows`` of an unpolished solve of :attr:`program`, and its time [s].

        In the program's own units; ``None`` unless the solver claims an optimum (at full or
        reduced accuracy) with finite duals.  What a caller needs that refines the answer
        from these multipliers itself (docs/design.md §30.7).
        """
        polish, self.polish = self.polish, False
        try:
            raw = self.solve()
        finally:
            self.polish = polish
        if raw.claimed != "optimal" or raw.z is None:
            return None, raw.solve_time_s
        y = np.asarray(raw.z, dtype=float)[rows].copy()
        return (y if np.isfinite(y).all() else None), raw.solve_time_s


def csc_with_values(M: sp.csc_matrix, values: np.ndarray) -> sp.csc_matrix:
    """``M``'s sparsity with other nonzero values."""
    return sp.csc_matrix((np.asarray(values, dtype=float), M.indices, M.indptr), shape=M.shape)


class RebuildingSolver(PersistentSolver):
    """Fallback persistent solver: keeps the program and solves it afresh each time."""

    def __init__(self, backend: Backend, program: ConicProgram) -> None:
        self.backend = backend
        self.program = program

    def update(self, A=None, b=None, q=None, P=None) -> None:
        """As :meth:`PersistentSolver.update`: :attr:`program` takes the new data."""
        p = self.program
        self.program = ConicProgram(
            p.P if P is None else P,
            p.q if q is None else q,
            p.A if A is None else A,
            p.b if b is None else b,
            p.cones,
            p.tolerance,
            p.scale,
            p.rows,
        )

    def solve(self) -> RawResult:
        """The answer of :attr:`program`, solved afresh by the backend."""
        return self.backend._solve(self.program)


class ScaledPersistent(PersistentSolver):
    """A backend's persistent solver behind the program's fixed equilibration.

    An update of the right-hand side only refreshes ``β`` (a new load needs no new
    factors); new ``A`` or ``P`` values get ``D`` and ``E`` fitted to them (O(nnz): factors
    fitted to other values, e.g. a column held at zero in one program and used in the
    next, mis-scale it).  A reduced-accuracy or failed answer is solved once more under
    :meth:`~forcedist.scaling.Scaling.uniform` (:meth:`Backend.second_scaling`).
    :attr:`program` is the program in its own (unscaled) units.
    """

    def __init__(self, backend: Backend, program: ConicProgram) -> None:
        self._backend = backend
        self._reset(program)

    def _reset(self, program: ConicProgram) -> None:
        self.program = program
        self._scaling = Scaling.of(program)
        self._inner = self._backend._persistent(self._scaling.apply(program))
        # each nonzero's column: the patterns of A and P are fixed until the next reset
        self._a_cols, self._p_cols = entry_columns(program.A), entry_columns(program.P)
        self._afac = self._scaling.a_factors(program.A, self._a_cols)
        sc = self._scaling
        self._dd = sc.p_factors(program.P, self._p_cols) / (sc.cost * sc.beta**2)  # D_i D_j
        self._q_zero = not program.q.any()  # (a zero q scales to zero: never re-sent)
        self._quadratic = bool(program.P.nnz)  # (with_rhs: unchanged by new values)
        self._row_of: tuple | None = None  # (E, rows, E[rows] as floats) of multipliers

    def update(self, A=None, b=None, q=None, P=None) -> None:
        """As :meth:`PersistentSolver.update`.

        A new sparsity of ``A`` or ``P`` rebuilds the equilibration and the inner solver;
        otherwise the new values go through :meth:`update_values`.
        """
        p = self.program
        new = ConicProgram(
            p.P if P is None else sp.triu(sp.csc_matrix(P), format="csc"),
            p.q if q is None else np.asarray(q, float),
            p.A if A is None else sp.csc_matrix(A),
            p.b if b is None else np.asarray(b, float),
            p.cones,
            p.tolerance,
            p.scale,
            p.rows,
        )
        if not (same_structure(new.A, p.A) and same_structure(new.P, p.P)):
            self._reset(new)
            return
        self.update_values(
            A=None if A is None else new.A.data,
            b=new.b if b is not None else None,
            q=new.q if q is not None else None,
            P=None if P is None else new.P.data,
        )

    def update_values(self, A=None, b=None, q=None, P=None) -> None:
        """As :meth:`PersistentSolver.update_values`, passed on scaled to the inner solver.

        New ``A`` or ``P`` values refit ``D`` and ``E``; a new ``b`` alone refreshes ``β`` (and
        ``c``); only the scaled data that changed is sent.
        """
        p = self.program
        self.program = ConicProgram(
            p.P if P is None else csc_with_values(p.P, P),
            p.q if q is None else q,
            p.A if A is None else csc_with_values(p.A, A),
            p.b if b is None else b,
            p.cones,
            p.tolerance,
            p.scale,
            p.rows,
        )
        old = self._scaling
        if b is not None and A is None and P is None and q is None:
            self._new_rhs(old)  # (a new load: the common case, kept lean)
            return
        if q is not None:
            self._q_zero = not self.program.q.any()
        if A is not None or P is not None:
            # new matrix values: new factors (O(nnz)); factors fitted to other values (a
            # column held at zero in one program and used in the next) mis-scale a program
            sc = Scaling.of(self.program)
        elif b is not None:
            sc = old.with_rhs(self.program)
        else:
            sc = old
        self._scaling = sc
        refactored = (
            sc is not old
            and (sc.col is not old.col or sc.row is not old.row)  # (with_rhs keeps both)
            and not (np.array_equal(sc.col, old.col) and np.array_equal(sc.row, old.row))
        )
        if refactored:
            self._afac = sc.a_factors(self.program.A, self._a_cols)
            self._dd = sc.p_factors(self.program.P, self._p_cols) / (sc.cost * sc.beta**2)
        kwargs: dict[str, np.ndarray] = {}
        if A is not None or refactored:
            kwargs["A"] = np.asarray(self.program.A.data, dtype=float) * self._afac
        if b is not None or refactored or sc.beta != old.beta:
            kwargs["b"] = sc.b(self.program.b)
        if (
            q is not None
            or refactored
            or (sc.cost * sc.beta != old.cost * old.beta and self.program.q.any())
        ):  # (a zero q scales to zero: nothing to send)
            kwargs["q"] = sc.q(self.program.q)
        if P is not None or refactored or sc.cost * sc.beta**2 != old.cost * old.beta**2:
            kwargs["P"] = (
                np.asarray(self.program.P.data, dtype=float) * self._dd * (sc.cost * sc.beta**2)
            )
        if kwargs:
            self._inner.update_values(**kwargs)

    def _new_rhs(self, old: Scaling) -> None:
        """:meth:`update_values` of a new ``b`` alone: ``β`` (and ``c``) refreshed.

        ``D``, ``E`` and the matrices' values stay; the scaled ``b`` is sent, and ``q`` or
        ``P`` only where their scaled values change (``q ≠ 0``, or ``c β²`` moved by rounding).
        """
        program = self.program
        sc = self._scaling = old.with_rhs(program, self._quadratic)
        q = P = None
        if sc.cost * sc.beta != old.cost * old.beta and not self._q_zero:
            q = sc.q(program.q)
        if sc.cost * sc.beta**2 != old.cost * old.beta**2:
            P = np.asarray(program.P.data, dtype=float) * self._dd * (sc.cost * sc.beta**2)
        self._inner.update_values(b=sc.b(program.b), q=q, P=P)

    def loosen(self, gap: float | None) -> None:
        """As :meth:`PersistentSolver.loosen`, passed on to the inner solver."""
        self._inner.loosen(gap)

    def multipliers(self, rows: slice) -> tuple[np.ndarray | None, float]:
        """As :meth:`PersistentSolver.multipliers`; only those rows are mapped back.

        (No primal answer, objective or second scaling: an inner solver with
        ``scaled_multipliers`` returns the scaled duals of ``rows`` alone.)
        """
        lean = getattr(self._inner, "scaled_multipliers", None)
        if lean is None:
            return super().multipliers(rows)
        z, elapsed = lean(rows)
        used = getattr(self._inner, "settings_used", None)
        if used is not None:
            self._backend.last_settings = dict(used)
        if z is None:
            return None, elapsed
        sc = self._scaling
        kept = self._row_of
        if kept is None or kept[0] is not sc.row or kept[1] != rows:
            kept = self._row_of = (sc.row, rows, sc.row[rows].tolist())
        # E z / (c beta) on floats: numpy's products and quotients, entry for entry
        cb = sc.cost * sc.beta
        y = [e * v / cb for e, v in zip(kept[2], z, strict=True)]
        return (np.array(y) if all(map(math.isfinite, y)) else None), elapsed

    def solve(self) -> RawResult:
        """The answer of :attr:`program` in its own units, polished (:func:`refined`).

        The polish only when :attr:`polish`.  A reduced-accuracy or failed answer is tried
        once more under the uniform scaling (:meth:`Backend.second_scaling`).
        """
        inner = self._inner.solve()
        raw = self._scaling.unscale(refined(self._inner.program, inner) if self.polish else inner)
        used = getattr(self._inner, "settings_used", None)
        if used is not None:
            self._backend.last_settings = dict(used)
        return self._backend.second_scaling(self.program, raw, self.polish)


def same_structure(M: sp.csc_matrix, N: sp.csc_matrix) -> bool:
    """True when two CSC matrices have the same shape and stored pattern."""
    return (
        M.shape == N.shape
        and np.array_equal(M.indptr, N.indptr)
        and np.array_equal(M.indices, N.indices)
    )


def refined(program: ConicProgram, raw: RawResult) -> RawResult:
    """``raw`` after the active-set polish of :mod:`forcedist.polish` where it applies.

    It applies to a claimed optimum whose active set fixes it; a reduced-accuracy optimum that
    polishes to a KKT point of the whole program is an optimum.
    """
    if raw.claimed != "optimal" or raw.x is None or raw.z is None:
        return raw
    better = polish(program, raw.x, raw.z)
    if better is None:
        return raw
    x, z = better
    obj = objective(program, x)
    return dataclasses.replace(
        raw, status="optimal", x=x, z=z, objective=obj, message=f"{raw.message} (polished)"
    )
