"""A distribution objective (docs/design.md §4): :class:`Objective` and its :class:`Outcome`.

Every objective is subject to ``G x = -w``, each atom in its friction cone and the
bounds ``fn_min <= fn <= fn_max``.  An objective either states one conic program
(:meth:`Objective.build`; the Distributor can then keep it for re-solves) or runs a
sequence of them (:meth:`Objective.run`, e.g. ``min_friction``'s bisection, §5's
``max_margin``).  The objectives themselves are listed in :mod:`.objectives`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeGuard

import numpy as np

from ..backends import Backend, RawResult
from ..conic import ConicProgram
from ..errors import InputError
from ..layout import Layout

if TYPE_CHECKING:
    from ..backends.base import SolvedResult


@dataclass
class Outcome:
    """What an objective returns to :func:`forcedist.solve`.

    Attributes
    ----------
    status
        ``optimal``, ``infeasible``, ``unbounded``, ``not_attained``, ``inaccurate`` (the
        solver's reduced-accuracy answer: see ``claimed``) or ``solver_error``: the
        objective's claim, which :func:`forcedist.distribution.solver.gated_solution` verifies.
    x
        Local coordinates of every atom (length ``layout.nx``) when optimal (or the
        reduced-accuracy distribution of an ``inaccurate`` one).
    mu
        Per-contact friction coefficients of the cones the status refers to
        (``None``: the contacts' own).  Used for the infeasibility certificate.
    claim_mu
        Per-contact friction coefficients of narrower cones that the answer claims its
        distribution lies in (``max_margin``: the cones opened to ``s*``), or ``None``.  The
        gate checks the distribution in the narrower of these and the cones of ``mu``; one
        outside them is ``inaccurate``, never ``infeasible`` (docs/design.md §14).
    solve_time_s
        Total backend time [s].
    solves
        Number of conic solves.
    values
        Objective-specific results: ``mu_required``, ``margin_level``, ``history`` ...
    message
        Why, in words (a solver's status word, a search's note).
    claimed
        With status ``inaccurate``: what the solver claimed (``optimal``, ``infeasible``,
        ``unbounded``); else equal to ``status``.
    attained_with
        With status ``not_attained``: the bound that would attain the value (``fn_max``).
    """

    status: str
    x: np.ndarray | None
    solve_time_s: float = 0.0
    solves: int = 0
    mu: np.ndarray | None = None
    claim_mu: np.ndarray | None = None
    values: dict[str, Any] = field(default_factory=dict)
    message: str = ""
    claimed: str = ""
    attained_with: str | None = None

    def __post_init__(self) -> None:
        if not self.claimed:
            self.claimed = self.status


class Objective:
    """Base class.  Subclasses set ``name``, ``options`` and override ``build`` or ``run``."""

    name: str = ""
    options: ClassVar[Mapping[str, Callable[[str, Any], Any]]] = {}
    """Allowed option names -> validator ``(field, value) -> value``."""

    def parse_options(self, raw: Mapping[str, Any]) -> dict[str, Any]:
        """Validate options; unknown names are errors naming ``objective.<key>``."""
        out = {}
        for key, value in raw.items():
            if key not in self.options:
                raise InputError(
                    f"objective.{key}",
                    f"unknown option for {self.name!r}",
                    value,
                    sorted(self.options),
                )
            out[key] = self.options[key](f"objective.{key}", value)
        return out

    def single_program(self) -> bool:
        """True when the objective is one conic program (see :meth:`build`)."""
        return type(self).build is not Objective.build and type(self).run is Objective.run

    def build(self, layout: Layout, options: Mapping[str, Any]) -> ConicProgram:
        """The conic program; its first ``layout.nx`` variables are ``x``."""
        raise NotImplementedError

    def run(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> Outcome:
        """Solve the objective; the default solves :meth:`build` once."""
        raw = backend.solve(self.build(layout, options))
        return outcome_from(raw, layout, recover=lambda x: self.recover(x, layout, options))

    def recover(self, x: np.ndarray, layout: Layout, options: Mapping[str, Any]) -> np.ndarray:
        """``x`` from the solution of :meth:`build`'s variables (identity unless shifted)."""
        return x

    def prepare(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> Any:
        """Optional per-layout state of a sequential objective (default ``None``: none).

        An objective that returns state here must accept it as ``run(..., state=state)``;
        :class:`~forcedist.Distributor` then passes it to every re-solve whose layout is
        ``layout.with_wrench(w)`` (same contacts, another load).
        """
        return None


def outcome_from(
    raw: RawResult,
    layout: Layout,
    mu: np.ndarray | None = None,
    recover: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Outcome:
    """Wrap one backend result (``recover`` maps the program's variables back to ``x``)."""
    x = None if raw.x is None else raw.x[: layout.nx]
    if x is not None and recover is not None:
        x = recover(x)
    return Outcome(raw.status, x, raw.solve_time_s, 1, mu, message=raw.message, claimed=raw.claimed)


def solved(raw: RawResult) -> TypeGuard[SolvedResult]:
    """Whether ``raw`` carries a distribution the solver claims optimal.

    The claim may be at full or at reduced accuracy (``inaccurate``); the verification gate judges
    it either way.
    """
    return raw.x is not None and raw.claimed == "optimal"
