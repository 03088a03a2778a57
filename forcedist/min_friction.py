"""The least common friction coefficient that admits a distribution (objective ``min_friction``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np

from . import _validate as v
from .backends import Backend, RawResult
from .conic import ProgramBuilder
from .layout import Layout
from .objectives import Objective, Outcome, register


class MinFriction(Objective):
    """The least common friction coefficient that admits a distribution (``mu_i`` ignored).

    Quasi-convex, solved by bisection on ``mu`` over conic feasibility problems; each
    feasible answer's own largest friction ratio tightens the upper end.  Option
    ``tol`` (default 1e-10) is the relative bracket width.  The forces returned are the
    least-norm distribution at ``mu_required``.
    """

    name = "min_friction"
    options: ClassVar[Mapping[str, Callable[[str, Any], Any]]] = {
        "tol": lambda f, x: v.number(f, x, minimum=0.0, strict=True)
    }

    def run(self, layout: Layout, backend: Backend, options: Mapping[str, Any]) -> Outcome:
        tol = options.get("tol", 1e-10)
        n = layout.n
        total = Outcome("optimal", None)

        def attempt(mu: float, quadratic: bool = False) -> RawResult:
            b = ProgramBuilder(layout.nx)
            layout.add_admissible(b, mu=np.full(n, mu))
            P = np.diag(2.0 * layout.weight_diagonal()) if quadratic else None
            raw = backend.solve(b.build(P, np.zeros(layout.nx)))
            total.solve_time_s += raw.solve_time_s
            total.solves += 1
            return raw

        raw = attempt(math.inf, quadratic=True)
        if raw.status != "optimal":
            total.status = raw.status
            total.mu = np.full(n, math.inf)
            total.message = raw.message
            return total
        # an upper end that is certainly feasible: slightly above the ratio of a solution
        ratio = _friction_ratio(layout, raw.x)
        hi = ratio * (1.0 + 1e-9) + 1e-12 if math.isfinite(ratio) else 1.0
        best = raw.x
        lo = 0.0
        raw0 = attempt(0.0)
        if raw0.status == "optimal":
            hi, best = 0.0, raw0.x
        else:
            check = attempt(hi)
            # the half-space answer may need fn = 0 with f_t != 0, or be inaccurate: grow
            while check.status != "optimal" and hi < _MU_CEILING:
                lo = hi if check.status == "infeasible" else lo
                hi *= 4.0
                check = attempt(hi)
            if check.status != "optimal":
                total.status = "infeasible"
                total.mu = np.full(n, _MU_CEILING)
                total.message = f"no friction coefficient up to {_MU_CEILING:g} suffices"
                return total
            best = check.x
        while hi - lo > tol * max(1.0, hi):
            mid = 0.5 * (lo + hi)
            r = attempt(mid)
            if r.status not in ("optimal", "infeasible"):
                # numerical trouble right at the threshold: the strictly convex variant
                # of the same feasibility question is better conditioned
                r = attempt(mid, quadratic=True)
            if r.status == "optimal":
                hi, best = mid, r.x
            elif r.status == "infeasible":
                lo = mid
            else:
                total.status = "solver_error"
                total.message = f"bisection at mu={mid}: {r.message}"
                return total
        final = attempt(hi, quadratic=True)
        x = final.x if final.status == "optimal" else best
        total.x = x[: layout.nx]
        total.values["mu_required"] = hi
        return total


_MU_CEILING = 1e8
"""Largest friction coefficient min_friction tries before it calls a problem infeasible."""


def _friction_ratio(layout: Layout, x: np.ndarray) -> float:
    """Largest friction ratio ``||f_t|| / fn`` over atoms (soft fingers: their ellipse)."""
    worst = 0.0
    for k, a in enumerate(layout.atoms):
        loc = layout.local(k, x)
        ft = math.hypot(loc[0], loc[1])
        fn = loc[2]
        if a.torsion is not None:
            fn = math.sqrt(max(fn**2 - (loc[3] / a.torsion) ** 2, 0.0))
        if ft <= 1e-12 * max(1.0, abs(loc[2])):
            continue
        worst = max(worst, ft / fn if fn > 0 else math.inf)
    return worst


register(MinFriction())
