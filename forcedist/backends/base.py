"""What every solver backend implements, and the raw result it returns."""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..conic import ConicProgram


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


class Backend(abc.ABC):
    """One solver route.  Subclasses set ``name`` and ``requires`` (the pip package)."""

    name: str = ""
    requires: str = ""
    supports_cones: tuple[str, ...] = ("zero", "nonneg", "soc", "pow3")

    def __init__(self, option: str | None = None) -> None:
        self.option = option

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

    @abc.abstractmethod
    def solve(self, program: ConicProgram) -> RawResult:
        """Solve ``program``; never raises for a solver-side failure (status instead)."""

    def persistent(self, program: ConicProgram) -> PersistentSolver:
        """A solver object that keeps the program's structure for re-solves."""
        return RebuildingSolver(self, program)


class PersistentSolver:
    """Re-solves a program whose ``P``, ``q``, ``A``, ``b`` values change but not its structure.

    Attributes
    ----------
    program
        The program as last updated.
    """

    program: ConicProgram

    def update(self, A: object | None = None, b: np.ndarray | None = None,
               q: np.ndarray | None = None, P: object | None = None) -> None:
        """New data; ``A`` and ``P`` as matrices (a new sparsity is allowed)."""
        raise NotImplementedError

    def update_values(self, A: np.ndarray | None = None, b: np.ndarray | None = None,
                      q: np.ndarray | None = None, P: np.ndarray | None = None) -> None:
        """New data with ``A`` and ``P`` given as the values of the stored nonzeros of the
        program the solver was made with (its CSC order; ``P`` upper triangular): the
        structure is not checked, so re-solves in a loop pay no conversion."""
        p = self.program
        self.update(
            A=None if A is None else csc_with_values(p.A, A), b=b, q=q,
            P=None if P is None else csc_with_values(p.P, P))

    def solve(self) -> RawResult:
        raise NotImplementedError


def csc_with_values(M: sp.csc_matrix, values: np.ndarray) -> sp.csc_matrix:
    """``M``'s sparsity with other nonzero values."""
    return sp.csc_matrix((np.asarray(values, dtype=float), M.indices, M.indptr), shape=M.shape)


class RebuildingSolver(PersistentSolver):
    """Fallback persistent solver: keeps the program and solves it afresh each time."""

    def __init__(self, backend: Backend, program: ConicProgram) -> None:
        self.backend = backend
        self.program = program

    def update(self, A=None, b=None, q=None, P=None) -> None:  # type: ignore[no-untyped-def]
        p = self.program
        self.program = ConicProgram(
            p.P if P is None else P, p.q if q is None else q, p.A if A is None else A,
            p.b if b is None else b, p.cones, p.tolerance)

    def solve(self) -> RawResult:
        return self.backend.solve(self.program)
