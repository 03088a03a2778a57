"""The conic programs of the min_friction search and the state they share.

- :meth:`Programs.least_norm`: least ``Σ weight ||f||²`` over ``F(mu)``;
- :meth:`Programs.margin_trial`: the Dinkelbach subproblem at ``mu`` (least shift ``t`` of
  every cone, normalised by the normal forces of the current upper distribution); its
  duals are an infeasibility certificate when ``t > 0``;
- :meth:`Programs.tau_trial`: the homogenised problem at ``mu`` (bounded however large the
  forces), ``tau = 1 / (1 + least Σ fn / F)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...backends import Backend, RawResult
from ...certificate import Certificate, certificate_value
from ...cones import cone_rows
from ...conic import ProgramBuilder
from ...layout import Layout, linear_rows
from ..objective import Outcome
from .levels import Scale
from .params import MU_FLOOR


class Programs:
    """One min_friction solve's layout, backend, bracket ``[lo, hi]`` and programs."""

    def __init__(self, layout: Layout, backend: Backend, tol: float, nested: bool = False) -> None:
        self.nested = nested
        self.layout = layout
        self.backend = backend
        self.tol = tol
        self.scale = Scale.of(layout)
        self.out = Outcome("optimal", None)
        self.history: list[dict[str, Any]] = []
        self.lo = 0.0
        self.hi = math.inf
        self.x_hi: np.ndarray | None = None
        self.cert_mu = 0.0
        self.attained = False  # proven: a distribution below the recession level exists
        self.no_squeeze = False  # proven: no squeeze exists (every F(mu) compact)
        self.conflict = False  # a certificate proved a level above hi
        self._trial_rows: dict[str, slice] = {}  # the named rows of the last margin trial

    def _solve(self, b: ProgramBuilder, P: np.ndarray | None, q: np.ndarray) -> RawResult:
        raw = self.backend.solve(b.build(P, q))
        self.out.solves += 1
        self.out.solve_time_s += raw.solve_time_s
        return raw

    def _mus(self, mu: float) -> np.ndarray:
        return np.full(self.layout.n, mu)

    def least_norm(self, mu: float, near: np.ndarray | None = None) -> RawResult:
        """Least ``Σ weight ||f||²`` over ``F(mu)``.

        With ``near`` (a distribution close to the answer) solved in ``d = x - near``, so that the
        solver's tolerances apply to ``d`` and not to forces that may be many times the load.
        """
        lay = self.layout
        b = ProgramBuilder(lay.nx)
        lay.add_admissible(b, mu=self._mus(mu))
        prog = b.build(np.diag(2.0 * lay.weight_diagonal()), np.zeros(lay.nx))
        if near is None:
            raw = self.backend.solve(prog)
        else:
            raw = self.backend.solve(prog.shifted(near))
            if raw.x is not None:
                raw.x = raw.x + near
        self.out.solves += 1
        self.out.solve_time_s += raw.solve_time_s
        return raw

    def margin_trial(self, mu: float) -> RawResult:
        """Dinkelbach subproblem at ``mu``.

        Least ``t >= -1`` with every atom ``k`` in its cone at ``mu`` shifted by ``t c_k``,
        ``fn >= 0``.

        Each cone row gets ``t fn_ref,k`` times its ``fn`` coefficient (point, exact:
        ``(||f_t|| - mu fn) / (mu fn_ref) <= t``), ``fn_ref`` the normal forces of the
        current upper distribution (at least 1e-3 of their largest): the normalisation of
        Crouzeix, Ferland and Schaible's method, whose levels converge superlinearly.
        ``t <= 0``: the distribution lies in the cones at ``mu``.
        """
        lay = self.layout
        nv = lay.nx + 1
        b = ProgramBuilder(nv)
        lay.add_equilibrium(b)  # rows["equilibrium"]: their duals are y
        self._add_limits(b)  # rows["limits"]: their duals are the multipliers
        lay.add_cones(b, mu=self._mus(math.inf))
        ref = self._fn_ref()
        for k, a in enumerate(lay.atoms):
            o = lay.offsets[k]
            for rows in cone_rows(mu, a.torsion, lay.cone):
                D = np.zeros((rows.D.shape[0], nv))
                D[:, o : o + a.size] = rows.D
                D[:, -1] = ref[k] * rows.D[:, 2] if rows.kind != "soc" else 0.0
                if rows.kind == "soc":
                    D[0, -1] = ref[k] * rows.D[0, 2]
                b.add_in_cone(rows.kind, D)
        e = np.zeros((1, nv))
        e[0, -1] = 1.0
        b.add_in_cone("nonneg", e, np.ones(1))
        q = np.zeros(nv)
        q[-1] = 1.0
        program = b.build(None, q)
        self._trial_rows = program.rows
        raw = self.backend.solve(program)
        self.out.solves += 1
        self.out.solve_time_s += raw.solve_time_s
        return raw

    def _limit_rows(self) -> list[tuple[str, int, np.ndarray, float]]:
        """Bound and linear rows ``D x + d >= 0`` on ``x``.

        ``(kind, index, D, d)`` with kind ``lower``/``upper`` (contact ``index``) or
        ``linear_lower``/``linear_upper`` (row ``index`` of :func:`~forcedist.layout.linear_rows`).
        """
        lay = self.layout
        rows: list[tuple[str, int, np.ndarray, float]] = []
        for i, c in enumerate(lay.contacts):
            if c.fn_min > 0.0:
                rows.append(("lower", i, lay.normal_map[i], -c.fn_min))
            if np.isfinite(c.fn_max):
                rows.append(("upper", i, -lay.normal_map[i], c.fn_max))
        M, c_lo, c_hi = linear_rows(lay)
        for j in range(len(c_lo)):
            if np.isfinite(c_lo[j]):
                rows.append(("linear_lower", j, M[j], -c_lo[j]))
            if np.isfinite(c_hi[j]):
                rows.append(("linear_upper", j, -M[j], c_hi[j]))
        return rows

    def _add_limits(self, b: ProgramBuilder) -> None:
        rows = self._limit_rows()
        if rows:
            D = np.zeros((len(rows), b.num_vars))
            D[:, : self.layout.nx] = np.array([r[2] for r in rows])
            b.add("nonneg", -D, np.array([r[3] for r in rows]), name="limits")

    def dual_certificate(self, raw: RawResult) -> Certificate | None:
        """The infeasibility certificate in the duals of a margin trial with ``t > 0``.

        ``y``: equilibrium duals; multipliers: the limit rows' duals.  Its dual objective is
        ``value - z_t = t``, so ``value > 0``; :func:`certified_level` checks it without the solver.
        """
        if raw.z is None:
            return None
        lay = self.layout
        z = np.asarray(raw.z, dtype=float)
        y = z[self._trial_rows["equilibrium"]].copy()
        limits = z[self._trial_rows["limits"]] if "limits" in self._trial_rows else z[:0]
        n_lin = len(linear_rows(lay)[1])
        mult = {
            "lower": np.zeros(lay.n),
            "upper": np.zeros(lay.n),
            "linear_lower": np.zeros(n_lin),
            "linear_upper": np.zeros(n_lin),
        }
        for r, (kind, idx, _, _) in enumerate(self._limit_rows()):
            mult[kind][idx] = max(limits[r], 0.0)
        value = certificate_value(
            lay, y, mult["lower"], mult["upper"], mult["linear_lower"], mult["linear_upper"]
        )
        return Certificate(
            y,
            mult["lower"],
            mult["upper"],
            value,
            False,
            linear_lower=mult["linear_lower"],
            linear_upper=mult["linear_upper"],
        )

    def _fn_ref(self) -> np.ndarray:
        """Per-atom normal forces of the current upper distribution [N] (floored)."""
        n_atoms = len(self.layout.atoms)
        if self.x_hi is None:
            return np.full(n_atoms, self.scale.F / n_atoms)
        fn = np.maximum(self.x_hi[self.layout.offsets + 2], 0.0)
        top = float(fn.max(initial=0.0))
        if not top > 0.0:
            return np.full(n_atoms, self.scale.F / n_atoms)
        return np.maximum(fn, 1e-3 * top)

    def tau_trial(self, mu: float) -> RawResult:
        """Homogenised problem at ``mu``: greatest ``tau`` with ``(x, tau)`` balancing ``tau w``.

        The bounds are ``tau``-scaled and ``tau + Σ fn / F = 1``.  ``x / tau`` is a distribution, so
        ``tau = 1 / (1 + least Σ fn / F)``.
        """
        lay = self.layout
        nv = lay.nx + 1
        F = self.scale.F
        b = ProgramBuilder(nv)
        A = np.zeros((6, nv))
        A[:, : lay.nx] = lay.G
        A[:, -1] = lay.w
        b.add("zero", A, np.zeros(6))
        norm = np.zeros((1, nv))
        norm[0, lay.offsets + 2] = 1.0 / F
        norm[0, -1] = 1.0
        b.add("zero", norm, np.ones(1))
        lay.add_cones(b, mu=self._mus(mu))
        for i, c in enumerate(lay.contacts):
            e = np.zeros(nv)
            e[: lay.nx] = lay.normal_map[i]
            if c.fn_min > 0.0:
                e2 = e.copy()
                e2[-1] = -c.fn_min
                b.add_in_cone("nonneg", e2[None, :])
            if np.isfinite(c.fn_max):
                e2 = -e
                e2[-1] = c.fn_max
                b.add_in_cone("nonneg", e2[None, :])
        M, c_lo, c_hi = linear_rows(lay)
        for bound, sign in ((c_lo, 1.0), (c_hi, -1.0)):
            rows = np.flatnonzero(np.isfinite(bound))
            if len(rows):
                D = np.zeros((len(rows), nv))
                D[:, : lay.nx] = sign * M[rows]
                D[:, -1] = -sign * bound[rows]
                b.add_in_cone("nonneg", D)
        e = np.zeros((1, nv))
        e[0, -1] = 1.0
        b.add_in_cone("nonneg", e)
        q = np.zeros(nv)
        q[-1] = -1.0
        return self._solve(b, None, q)

    def _record(self, mu: float, kind: str, verdict: str, level: float | None = None) -> None:
        self.history.append(
            {
                "mu": float(mu),
                "program": kind,
                "verdict": verdict,
                "level": None if level is None else float(level),
            }
        )

    def _violation(self, x: np.ndarray, mu: float) -> float:
        """Largest violation of balance, limits, ``fn >= 0`` and the cones at ``mu`` by ``x``.

        Relative to the load scale (moments: to load x length).
        """
        lay, sc = self.layout, self.scale
        if not np.all(np.isfinite(x[: lay.nx])):
            return math.inf
        r = lay.G @ x[: lay.nx] + lay.w
        worst = max(float(np.linalg.norm(r[:3])), float(np.linalg.norm(r[3:])) / sc.L)
        fn = lay.normal_map @ x[: lay.nx]
        for i, c in enumerate(lay.contacts):
            worst = max(worst, c.fn_min - fn[i], fn[i] - c.fn_max)
        M, lo, up = linear_rows(lay)
        if len(lo):
            v = M @ x[: lay.nx]
            with np.errstate(invalid="ignore"):
                worst = max(worst, float(np.max(np.r_[lo - v, v - up, -np.inf])))
        for k, a in enumerate(lay.atoms):
            loc = lay.local(k, x)
            for rows in cone_rows(mu, a.torsion, lay.cone):
                s = rows.D @ loc
                if rows.kind == "soc":
                    worst = max(worst, float(np.linalg.norm(s[1:]) - s[0]))
                elif rows.kind == "nonneg":
                    worst = max(worst, float(-s.min()))
                else:
                    worst = max(worst, float(np.abs(s).max()))
        return worst / sc.F

    def trial(self, mu: float) -> bool | None:  # pragma: no cover - see search.Search
        """Decide level ``mu`` (:meth:`forcedist.distribution.min_friction.search.Search.trial`)."""
        raise NotImplementedError

    def width(self) -> float:
        """Bracket width to reach: ``tol * max(hi, MU_FLOOR)``."""
        return self.tol * max(self.hi, MU_FLOOR)
