"""What a distribution problem optimises (docs/design.md §4): every objective, in one table.

:data:`OBJECTIVES` lists them by name: the single-program ones here (``feasible``,
``min_norm``, ``track``, ``min_peak``, ``max_force_margin``), the sequential ones in
their own modules (``max_margin``: :mod:`.margin`; ``min_friction``:
:mod:`.min_friction`) and ``min_torque`` (:mod:`.min_torque`, robot stances).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import scipy.sparse as sp

from .. import _validate as v
from ..backends import Backend, RawResult
from ..cones import cone_rows
from ..conic import ConicProgram, ProgramBuilder, diagonal_csc
from ..errors import InputError
from ..layout import Layout
from ..solution import Solution
from ..verify import load_scale
from .margin.max_margin import MaxMargin
from .min_friction import MinFriction
from .min_torque import MinTorque
from .objective import Objective, Outcome, outcome_from, solved

if TYPE_CHECKING:
    from ..backends.base import SolvedResult

__all__ = [
    "OBJECTIVES",
    "AtomReference",
    "Feasible",
    "MaxForceMargin",
    "MinNorm",
    "MinPeak",
    "Objective",
    "Outcome",
    "Track",
    "get_objective",
    "objective_names",
    "outcome_from",
    "solved",
]


# ---------------------------------------------------------------------------------------
class Feasible(Objective):
    """Any admissible distribution (``P = 0``), or an infeasibility certificate."""

    name = "feasible"

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """The admissible set with a zero objective."""
        b = ProgramBuilder(layout.nx)
        layout.add_admissible(b)
        return b.build(None, np.zeros(layout.nx))


class MinNorm(Objective):
    """Minimise ``Σ weight_i ||f_i||²`` [N²] (unique; surfaces: over vertex forces)."""

    name = "min_norm"

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """The admissible set with the objective ``Σ weight_i ||f_i||²`` [N²]."""
        P = diagonal_csc(2.0 * layout.weight_diagonal())
        rows = layout.point_admissible()  # (point atoms: the builder's program, written direct)
        if rows is not None:
            A, b, cones, named = rows
            return ConicProgram(P, np.zeros(layout.nx), A, b, cones, None, rows=named)
        builder = ProgramBuilder(layout.nx)
        layout.add_admissible(builder)
        return builder.build(P, np.zeros(layout.nx))


@dataclass(frozen=True)
class AtomReference:
    """A previous solution's per-atom world forces [N] (m, 3) and torsions [N·m] (m,)."""

    names: tuple[str, ...]
    forces: np.ndarray
    torsions: np.ndarray

    @classmethod
    def from_solution(cls, sol: Solution) -> AtomReference:
        """The per-atom world forces [N] and torsions [N·m] of ``sol``'s distribution.

        Raises :class:`~forcedist.errors.InputError` (``reference``) when ``sol`` carries none.
        """
        layout, x = sol.layout, sol.x
        if layout is None or x is None:
            raise InputError(
                "reference",
                f"a Solution used as a reference must carry a distribution (status {sol.status!r})",
                sol.status,
            )
        forces = np.array([a.frame @ layout.local(k, x)[:3] for k, a in enumerate(layout.atoms)])
        tors = np.array(
            [
                layout.local(k, x)[3] if a.torsion is not None else 0.0
                for k, a in enumerate(layout.atoms)
            ]
        )
        return cls(tuple(sol.contacts), forces, tors)


def _reference(field_name: str, value: Any) -> np.ndarray | AtomReference:
    """Reference forces ``(n, 3)`` [N], or a previous optimal Solution of the same contacts."""
    if isinstance(value, Solution):
        if value.status != "optimal" or value.x is None or value.layout is None:
            raise InputError(field_name, "a reference solution must be optimal", value.status)
        return AtomReference.from_solution(value)
    return v.matrix(field_name, value, None, 3)


class Track(Objective):
    """Minimise ``Σ weight_i ||f_i - f_ref,i||²``: stay near a previous solution.

    Option ``reference``: the reference forces [N], shape ``(n, 3)``, world (a surface's
    reference is its total force, shared evenly by its vertices), or a previous optimal
    :class:`~forcedist.Solution` of the same contacts, whose every vertex force and
    torsional moment is then tracked (what a controller wants).
    """

    name = "track"
    options: ClassVar[Mapping[str, Callable[[str, Any], Any]]] = {"reference": _reference}

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """The program in ``d = x - x_ref``, well conditioned when ``x`` is near ``x_ref``."""
        W, x_ref = self._reference_local(layout, options)
        b = ProgramBuilder(layout.nx)
        layout.add_admissible(b)
        return b.build(sp.diags(2.0 * W), -2.0 * W * x_ref).shifted(x_ref)

    def recover(self, x: np.ndarray, layout: Layout, options: Mapping[str, Any]) -> np.ndarray:
        """``x`` from :meth:`build`'s variable ``d = x - x_ref``."""
        return x + self._reference_local(layout, options)[1]

    def _reference_local(self, layout: Layout, options: Mapping[str, Any]):
        ref = options.get("reference")
        if ref is None:
            raise InputError("objective.reference", "track needs reference forces (n, 3) [N]")
        if isinstance(ref, AtomReference):
            names = tuple(c.name for c in layout.contacts)
            if ref.names != names or len(ref.forces) != len(layout.atoms):
                raise InputError(
                    "objective.reference", "the reference solution has other contacts", ref.names
                )
            x = np.zeros(layout.nx)
            for k, a in enumerate(layout.atoms):
                o = layout.offsets[k]
                x[o : o + 3] = a.frame.T @ ref.forces[k]
                if a.torsion is not None:
                    x[o + 3] = ref.torsions[k]
            return layout.weight_diagonal(), x
        if ref.shape != (layout.n, 3):
            raise InputError(
                "objective.reference", f"must have shape ({layout.n}, 3), got {ref.shape}", ref
            )
        return layout.weight_diagonal(), layout.world_to_local(ref)


class MinPeak(Objective):
    """Minimise ``max_i ||f_i||`` [N] (surfaces: the total force); the answer is unique.

    The least peak ``t*`` [N] rarely fixes the distribution.  The distribution returned is

        x̂ = argmin  Σ weight_i ||f_i||²   over admissible x with  max_i ||f_i|| <= c,
        c = t* (1 + PEAK_SLACK) + 1e-12 F                          (F: the load scale),

    a strictly convex program, so ``x̂`` is unique.  It is exactly what it says: the peak of
    ``x̂`` is within ``PEAK_SLACK = 1e-7`` (relative) of ``t*``, and its norm is no larger than
    that of the least-norm distribution among the exact minimisers of the peak (the slack
    only enlarges the set).  ``t*`` is reported as ``info["peak"]``.

    Computation (three conic solves at most):

    1. ``t* = min t`` subject to ``||f_i|| <= t`` and admissibility.
    2. The least-norm admissible distribution (the ``min_norm`` answer).  If its peak is at
       most ``c`` it is ``x̂``: it minimises the norm over a superset and lies in the set.
       This is the nearly degenerate case that a capped program cannot be trusted with:
       when the unconstrained least-norm point sits at the peak (a tripod with its centre
       of mass over the centroid: every foot carries ``w/3``, ``t* = ||w||/3``), the caps
       are inactive by only ``PEAK_SLACK t*``, their gradients are dependent on the
       equilibrium rows (a singular active KKT system, cond ~1e15), and the interior-point
       solver stops at reduced accuracy ~1e-7 F away.
    3. Otherwise the capped least-norm program; at its optimum some cap is active with a
       positive multiplier (else step 2's point would be the answer).
    """

    name = "min_peak"
    PEAK_SLACK: ClassVar[float] = 1e-7

    def run(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> Outcome:
        """The three stages of the class docstring; ``values["peak"]`` is ``t*`` [N]."""
        first = backend.solve(self.build(layout, options))
        out = outcome_from(first, layout)
        if not solved(first):
            return out
        peak = float(first.x[-1])
        out.values["peak"] = peak
        cap = peak * (1.0 + self.PEAK_SLACK) + 1e-12 * load_scale(layout)  # relative
        weights = sp.diags(2.0 * layout.weight_diagonal())
        least = self._stage(out, backend.solve(MinNorm().build(layout, options)))
        if solved(least) and self._peak(layout, least.x[: layout.nx]) <= cap:
            self._take(out, least, layout)
            return out
        b = ProgramBuilder(layout.nx)
        layout.add_admissible(b)
        self._add_caps(b, layout, None, cap)
        second = self._stage(out, backend.solve(b.build(weights, np.zeros(layout.nx))))
        if solved(second):
            self._take(out, second, layout)
        return out

    @staticmethod
    def _peak(layout: Layout, x: np.ndarray) -> float:
        """``max_i ||f_i||`` [N] of the local coordinates ``x``."""
        F = (layout.force_matrix @ x[: layout.nx]).reshape(layout.n, 3)
        return float(np.max(np.linalg.norm(F, axis=1)))

    @staticmethod
    def _add_caps(b: ProgramBuilder, layout: Layout, t: int | None, cap: float = 0.0) -> None:
        """One second-order cone ``(t + cap, f_i)`` per contact (``t = None``: only ``cap``).

        The rows of contact ``i`` are ``4 i .. 4 i + 3``: the cap, then ``f_i`` (world);
        built from the sparse force map in O(nonzeros).
        """
        F = sp.coo_matrix(layout.force_matrix)
        n = layout.n
        rows = [4 * (F.row // 3) + 1 + F.row % 3]
        cols = [F.col]
        vals = [F.data]
        if t is not None:
            rows.append(4 * np.arange(n))
            cols.append(np.full(n, t))
            vals.append(np.ones(n))
        b.add_in_cone_triplets(
            "soc",
            np.concatenate(rows),
            np.concatenate(cols),
            np.concatenate(vals),
            np.tile([cap, 0.0, 0.0, 0.0], n),
            [4] * n,
        )

    @staticmethod
    def _stage(out: Outcome, raw: RawResult) -> RawResult:
        out.solves += 1
        out.solve_time_s += raw.solve_time_s
        return raw

    @staticmethod
    def _take(out: Outcome, raw: SolvedResult, layout: Layout) -> None:
        out.x = raw.x[: layout.nx]
        out.status, out.claimed, out.message = raw.status, raw.claimed, raw.message

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """Stage 1: least ``t`` with ``||f_i|| <= t`` over the admissible set.

        Variables ``(x, t)``, ``t`` last [N].
        """
        nv = layout.nx + 1
        b = ProgramBuilder(nv)
        layout.add_admissible(b)
        self._add_caps(b, layout, nv - 1)
        q = np.zeros(nv)
        q[-1] = 1.0
        return b.build(None, q)


class MaxForceMargin(Objective):
    """Maximise ``min_i d_i``, ``d_i = fn sin(alpha) - ||f_t|| cos(alpha)`` [N].

    ``d_i`` is the distance from the force to its cone's boundary (for a pyramid: to the
    nearest facet plane); every atom of a surface counts.  Without ``fn_max`` the
    internal forces can make it grow without limit: status ``unbounded``.
    """

    name = "max_force_margin"

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """The program of greatest ``t`` with ``t <= d_i`` at every atom over the admissible set.

        Variables ``(x, t)``, ``t`` last [N]; for a pyramid atom ``d_i`` is the distance to each
        facet plane (rows with unit normals).
        """
        nv = layout.nx + 1
        b = ProgramBuilder(nv)
        layout.add_admissible(b)
        for k, a in enumerate(layout.atoms):
            o = layout.offsets[k]
            alpha = math.atan(a.mu)
            if layout.cone.type == "pyramid" and a.mu > 0:
                rows = cone_rows(a.mu, None, layout.cone)[0].D
                rows = rows / np.linalg.norm(rows, axis=1, keepdims=True)
                r, c = np.nonzero(rows)
                h = rows.shape[0]
                b.add_in_cone_triplets(
                    "nonneg",
                    np.concatenate([r, np.arange(h)]),
                    np.concatenate([o + c, np.full(h, nv - 1)]),
                    np.concatenate([rows[r, c], -np.ones(h)]),
                    np.zeros(h),
                )
                continue
            b.add_in_cone_triplets(
                "soc",
                np.array([0, 0, 1, 2]),
                np.array([o + 2, nv - 1, o, o + 1]),
                np.array([math.sin(alpha), -1.0, math.cos(alpha), math.cos(alpha)]),
                np.zeros(3),
            )
        q = np.zeros(nv)
        q[-1] = -1.0
        return b.build(None, q)


OBJECTIVES: dict[str, Objective] = {
    obj.name: obj
    for obj in (
        Feasible(),
        MinNorm(),
        Track(),
        MinPeak(),
        MaxForceMargin(),
        MaxMargin(),
        MinFriction(),
        MinTorque(),
    )
}
"""Every objective, by name: the one list (a new objective is one entry here)."""


def objective_names() -> list[str]:
    """Names of every objective."""
    return sorted(OBJECTIVES)


def get_objective(name: str) -> Objective:
    """The objective called ``name``.

    Raises
    ------
    UnknownNameError
        No objective has that name (field ``objective.name``).
    """
    v.choice("objective.name", name, OBJECTIVES)
    return OBJECTIVES[name]
