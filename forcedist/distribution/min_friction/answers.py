"""The answers of a min_friction search (docs/design.md §min_friction).

The least-norm distribution at ``mu_required``, the attainment test (``not_attained`` with the bound
that would attain it), and the infeasible and undecided outcomes.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ...certificate import CERT_REACH, Certificate, find_certificate, verify_certificate
from ...layout import Layout, LinearForceConstraint
from ...verify import load_scale
from ..body import Body
from ..objective import Outcome
from .levels import certified_level
from .limit import limit_point
from .params import (
    ATTAIN_LEVELS,
    ATTAIN_RATIO,
    FEAS_TOL,
    FINISH_SLACKS,
    HANDOFF_TOL,
    MAX_TRIALS,
    MU_CEILING,
    MU_FLOOR,
    REFINE_PASSES,
    WIDE_TOL,
)
from .programs import Programs


class Answers(Programs):
    """How a search ends: each method returns the :class:`~..objective.Outcome`."""

    if TYPE_CHECKING:

        def run(self) -> Outcome:
            """The search itself, defined by the subclass :class:`.search.Search`."""

        def _midpoint(self) -> float:
            """The bisection point of the bracket, defined by :class:`.search.Search`."""

    def _finish(self) -> Outcome:
        """The answer at a closed bracket, unless the infimum is not attained.

        The least-norm distribution at ``mu_required = hi (1 + s)`` for the first slack ``s`` of
        ``FINISH_SLACKS`` whose solve checks (just above a certified ``lo`` the admissible set is a
        sliver a solver may fail on).
        """
        hi = self.hi
        if not (self.nested or self.attained) and self._not_attained():
            return self._approached()
        best: tuple[float, float, np.ndarray] | None = None  # least-norm (violation, mu, x)
        for slack in FINISH_SLACKS:
            mu_f = hi * (1.0 + slack) if hi > 0.0 else 0.0
            for near in (None, self.x_hi):
                raw = self.least_norm(mu_f, near)
                if raw.claimed != "optimal" or raw.x is None:
                    continue
                bad = self._violation(raw.x, mu_f)
                if bad <= FEAS_TOL:
                    return self._limit(mu_f, self._refined(mu_f, raw.x))
                if best is None or bad < best[0]:
                    best = (bad, mu_f, raw.x)
            if hi == 0.0:
                break
        # the least-norm solves stayed inaccurate: the bracket's own (checked)
        # distribution is still an answer, though not the least-norm one
        own = math.inf if self.x_hi is None else self._violation(self.x_hi, hi)
        ln_bad = math.inf if best is None else best[0]
        if self.x_hi is not None and own <= FEAS_TOL:
            out = self._answer(hi, self.x_hi)
            out.message = (
                f"the least-norm solve at mu_required stayed inaccurate (violation "
                f"{ln_bad:.1e} of the load): the forces are the bracket's "
                "distribution, not the least-norm one"
            )
            out.values["least_norm"] = False
            return out
        if self.x_hi is not None and own <= min(ln_bad, HANDOFF_TOL):
            best = (own, hi, self.x_hi)
        if best is not None and best[0] <= HANDOFF_TOL:
            # the verification gate polishes this answer or reports it inaccurate
            out = self._answer(best[1], best[2])
            out.message = (
                f"answer at reduced accuracy (violation {best[0]:.1e} of the load) "
                "handed to the verification gate"
            )
            return out
        return self._undecided(hi)

    def _limit(self, mu: float, x: np.ndarray) -> Outcome:
        """The answer at the limit point ``(mu*, x*)``, else the least-norm ``x`` at ``mu``.

        The limit point is used where Newton's method finds it (:func:`.limit.limit_point`: the
        limit of the least-norm answers as the slack vanishes) and it checks and lies in the
        bracket.
        """
        lim = limit_point(self.layout, x, mu, self.scale)
        if lim is not None:
            mu_s, x_s = lim
            # the bracket holds mu* to its width (hi may sit below the exact mu* by what
            # the gate's tolerance buys)
            if (
                self.lo - self.width() <= mu_s <= max(mu, self.hi + self.width())
                and self._violation(x_s, mu_s) <= FEAS_TOL
            ):
                out = self._answer(mu_s, x_s)
                out.values["limit_point"] = True
                return out
        return self._answer(mu, x)

    def _refined(self, mu: float, x: np.ndarray) -> np.ndarray:
        """The least-norm solve at ``mu`` repeated in ``d = x' - x`` (REFINE_PASSES times).

        Near ``mu*`` the admissible set is a sliver along which ``||f||²`` is flat to first order,
        so a relative objective gap ``eps`` leaves ``sqrt(eps)`` errors in the forces; in ``d`` the
        objective is the small change, and the gap applies to it.  A pass is kept when it checks and
        does not raise the norm.
        """
        w = self.layout.weight_diagonal()
        for _ in range(REFINE_PASSES):
            raw = self.least_norm(mu, x)
            if raw.claimed != "optimal" or raw.x is None:
                break
            better = raw.x[: self.layout.nx]
            if self._violation(better, mu) > FEAS_TOL or float(w @ better**2) > float(
                w @ x[: self.layout.nx] ** 2
            ):
                break
            step = float(np.max(np.abs(better - x[: self.layout.nx]), initial=0.0))
            x = better
            if step <= 1e-12 * self.scale.F:
                break
        return x

    def _not_attained(self) -> bool:
        """Whether the least total normal force tends to infinity as ``mu`` decreases to ``lo``.

        It does when ``T`` (see :meth:`tau_trial`) falls by more than ``1 / ATTAIN_RATIO`` from
        each level ``lo + ATTAIN_LEVELS w`` to the next: a blow-up keeps falling at every
        decade, a large but bounded squeeze levels off (the last level is solved only when
        the first two fall).
        """
        w = max(self.lo, MU_FLOOR)
        taus: list[float] = []
        for frac in ATTAIN_LEVELS:
            raw = self.tau_trial(self.lo + frac * w)
            if raw.claimed != "optimal" or raw.x is None:
                return False
            taus.append(float(raw.x[-1]))
            self.out.values["tau"] = taus
            if len(taus) > 1 and not (taus[-2] > 0.0 and taus[-1] < ATTAIN_RATIO * taus[-2]):
                return False
        return True

    def _stopped(self, mu: float) -> Outcome:
        """The outcome when a level the solver could not decide stopped the search.

        An infimum only approached, or a wider certified bracket (proofs further below ``hi``):
        within ``WIDE_TOL`` still ``optimal`` (the message states it), else undecided.
        """
        if not (self.nested or self.attained) and self._not_attained():
            return self._approached()
        for k in (2.0, 5.0, 10.0, 30.0, 100.0):
            if self.hi - self.lo <= k * self.width():
                break
            if self.trial(max(self.lo, self.hi - k * self.width())) is False:
                break
        # bisection over the whole bracket: levels just below an ill-conditioned mu* are
        # often undecided while those further down are proven empty and those between hold
        # distributions admissible to the gate's tolerance
        for _ in range(MAX_TRIALS):
            if self.hi - self.lo <= self.width() or self.trial(self._midpoint()) is None:
                break
        if self.hi - self.lo <= WIDE_TOL * max(self.hi, MU_FLOOR):
            out = self._finish()
            if out.status == "optimal" and self.hi - self.lo > self.width():
                out.message = (
                    f"mu* is proven in [{self.lo:.12g}, {self.hi:.12g}] (wider than "
                    f"tol: the solver could not decide mu={mu:.12g})"
                )
            return out
        return self._undecided(mu)

    def _recession_level(self) -> float | None:
        """``mu_rec``: the least common ``mu`` whose cones hold a squeeze.

        A squeeze is a direction ``d != 0`` with ``G d = 0``, ``fn_max`` contacts idle, linear
        limits' recession; ``mu_rec`` is found by the same search on that problem normalised by
        ``Σ fn = 1`` [N] (a compact set: attained).  An infimum only approached is approached along
        such directions, so ``mu_rec <= mu*``; it is the value reported when it lies in the bracket
        (it is computed to full accuracy, unlike the blown-up bracket).  When that search proves
        that no squeeze exists (e.g. every contact has a finite ``fn_max``), ``None`` with
        :attr:`no_squeeze` set: every ``F(mu)`` is then compact and the infimum attained.
        """
        prob = self.layout.problem
        contacts = tuple(
            dataclasses.replace(c, fn_min=0.0, fn_max=0.0 if math.isfinite(c.fn_max) else math.inf)
            for c in prob.contacts
        )
        cons = [
            LinearForceConstraint(
                c.C,
                np.where(np.isfinite(c.lower), 0.0, -math.inf),
                np.where(np.isfinite(c.upper), 0.0, math.inf),
            )
            for c in prob.constraints
        ]
        normals = np.concatenate([c.normal for c in prob.contacts])[None, :]
        cons.append(LinearForceConstraint(normals, np.ones(1), np.ones(1)))
        body = Body(mass=0.0, com=prob.reference_point)
        rec = prob.replace(contacts=contacts, constraints=tuple(cons), body=body)
        search = type(self)(Layout(rec), self.backend, self.tol, nested=True)
        out = search.run()
        self.out.solves += out.solves
        self.out.solve_time_s += out.solve_time_s
        # infeasible: no squeeze within the certificate's reach (Σ ||d_k|| <= CERT_REACH F,
        # docs/design.md §14), which holds every squeeze of the cones of mu <= hi (Σ ||d_k||
        # <= sqrt(1 + hi²) at Σ fn = 1; a margin of 1e3 for torsion and rounding)
        reach = 1e-3 * CERT_REACH * load_scale(search.layout)
        self.no_squeeze = out.status == "infeasible" and math.hypot(1.0, self.hi) <= reach
        if out.status != "optimal":
            return None
        return search.hi

    def _approached(self) -> Outcome:
        """``not_attained`` at the recession level, unless a distribution below it refutes that.

        Below ``mu_rec`` no squeeze exists, so every ``F(mu)`` there is compact and a nonempty one
        makes the infimum attained (huge but bounded forces can mislead the attainment test); the
        search then closes the bracket and answers as attained.
        """
        out = self.out
        lo = self.lo
        rec = self._recession_level()
        if self.no_squeeze or (  # (no squeeze: every F(mu) compact, the infimum attained)
            rec is not None
            and rec - self.lo > self.width()
            and self.trial(0.5 * (self.lo + min(rec, self.hi))) is True
            and self.hi < rec
        ):
            self.attained = True
            for _ in range(MAX_TRIALS):
                if self.hi - self.lo <= self.width() or self.trial(self._midpoint()) is None:
                    break
            if self.hi - self.lo <= WIDE_TOL * max(self.hi, MU_FLOOR):
                return self._finish()
            return self._undecided(self.hi)
        slack = 10.0 * self.width()
        if rec is not None and self.lo - slack <= rec <= self.hi + slack:
            lo = rec
        out.status = out.claimed = "not_attained"
        out.attained_with = "fn_max"
        out.x = None
        out.mu = self._mus(lo)
        out.values["mu_required"] = lo
        out.values["attained_with"] = "fn_max"
        out.values["bracket"] = [float(lo), float(self.hi)]
        out.message = (
            f"the friction needed tends to {lo:.10g} as the squeeze grows without "
            "bound; set fn_max to get a finite answer"
        )
        return out

    def _answer(self, mu: float, x: np.ndarray) -> Outcome:
        if self.conflict:  # never an answer below a level a certificate proved empty
            out = self._undecided(mu)
            out.message = (
                f"undecided: a certificate proves mu* >= {self.lo:.10g}, above a "
                "distribution that balanced the load only to the tolerance"
            )
            return out
        out = self.out
        out.status = out.claimed = "optimal"
        out.x = x[: self.layout.nx].copy()
        out.mu = self._mus(mu)
        out.values["mu_required"] = float(mu)
        out.values["bracket"] = [float(min(self.lo, mu)), float(min(self.hi, mu))]
        return out

    def _certificate_at_inf(self) -> Certificate | None:
        """The certificate search for half-space contacts (``mu = inf``)."""
        self.out.solves += 1
        return find_certificate(self.layout, self.backend, mu=self._mus(math.inf))

    def _infeasible_at_inf(self, cert: Certificate | None = None) -> Outcome:
        """Even half-space contacts (``fn >= 0``, ``mu = inf``) cannot balance the load.

        ``cert``: a certificate at ``mu = inf`` already found (else it is searched).
        """
        inf = self._mus(math.inf)
        if cert is None:
            cert = self._certificate_at_inf()
        level = -math.inf if cert is None else certified_level(self.layout, cert)
        self._record(
            math.inf, "certificate", "infeasible" if level > -math.inf else "undecided", level
        )
        at_inf = cert is not None and verify_certificate(self.layout, cert, inf)
        if cert is None or (level < MU_CEILING and not at_inf):
            return self._undecided(math.inf)
        out = self.out
        out.status = out.claimed = "infeasible"
        # the certificate's tangential parts vanish to the solver's accuracy: it proves
        # every mu up to ``level`` exactly, and mu = inf to verify_certificate's tolerance
        out.mu = inf if at_inf else self._mus(level)
        out.values["certified_mu"] = level
        out.message = (
            "no friction coefficient suffices: normal forces (fn >= 0) cannot balance the load"
        )
        return out

    def _no_mu(self) -> Outcome:
        out = self.out
        out.status = out.claimed = "infeasible"
        out.mu = self._mus(self.cert_mu)
        out.message = f"no friction coefficient up to {self.cert_mu:.6g} suffices"
        return out

    def _undecided(self, mu: float) -> Outcome:
        out = self.out
        out.status = out.claimed = "inaccurate"  # no claim: the gate keeps it undecided
        out.x = None
        out.mu = None
        out.message = (
            f"undecided at mu={mu:.10g}: the solver could not decide this level; "
            f"mu* is proven in [{self.lo:.10g}, {self.hi:.10g}]"
        )
        out.values["bracket"] = [float(self.lo), float(self.hi)]
        return out
