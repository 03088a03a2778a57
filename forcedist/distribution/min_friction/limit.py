"""The limit point ``(mu*, x*)`` of min_friction by Newton's method (docs/design.md §min_friction).

Near ``mu*`` the admissible set is a sliver: the least-norm distribution at ``mu* (1 + s)``
lies about ``sqrt(s)`` (round cones) or ``C s`` with a large ``C`` (nearly degenerate
pyramids) from its limit, so no slack a conic solver resolves gives forces to 1e-7 of the
load.  Where ``F(mu*)`` is one point, that point is a non-degenerate KKT point of ``min mu``
over ``F(mu)`` restricted to the active set: ``G x = -w``, the active bounds and linear rows
held as equalities, atoms at the apex held at zero, and every active cone constraint on its
boundary: ``mu² (fn² - (m / gamma)²) - |f_t|² = 0`` for a round cone, ``(D0 + mu D1) x_k = 0``
for a pyramid facet (rows normalised so that they are affine in ``mu``).  Newton's method on
that square system, started from the least-norm answer and least-squares multipliers,
converges quadratically; the point is accepted only if the system is well conditioned (then
``F(mu*)`` is that single point, the limit of every least-norm answer), every multiplier has
its sign and every inactive cone, bound and row still holds.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ...cones import cone_rows
from ...layout import Layout, linear_rows
from .levels import Scale

ACTIVE_RTOL = 1e-6
"""A cone constraint within this (relative to ``mu |x_k|``) of its boundary is active."""
APEX_TOLS = (1e-9, 1e-6, 1e-3)
"""An atom carrying less than this fraction of the load sits at the apex (held at zero);
tried in turn, since above ``mu*`` an atom that is idle at the limit may carry a little."""
LIMIT_TOL = 1e-7
"""A bound or linear row within this fraction of the load is active."""
NEWTON_TOL = 1e-13
"""Newton stops when the scaled KKT residual is below this (rounding leaves a few 1e-14)."""
ACCEPT_RESIDUAL = 1e-11
"""Largest scaled KKT residual of an accepted limit point."""
MAX_NEWTON = 30
DUAL_TOL = 1e-9
"""Slack a multiplier may leave on its sign or dual cone (scaled units)."""
MAX_COND = 1e12
"""Largest condition number of the KKT matrix at the limit point (beyond: degenerate)."""


@dataclass(frozen=True)
class _Constraint:
    """One cone constraint of atom ``k`` in scaled local coordinates, ``>= 0`` inside.

    The round cone's quadratic (``D0`` is ``None``) or a pyramid row ``(D0 + mu D1) · x_k``.
    """

    k: int
    D0: np.ndarray | None = None
    D1: np.ndarray | None = None

    def value(self, loc: np.ndarray, mu: float) -> float:
        if self.D0 is None or self.D1 is None:
            m2 = float(loc[3]) ** 2 if loc.size == 4 else 0.0
            return mu * mu * (float(loc[2]) ** 2 - m2) - float(loc[0]) ** 2 - float(loc[1]) ** 2
        return float((self.D0 + mu * self.D1) @ loc)

    def derivatives(
        self, loc: np.ndarray, mu: float
    ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, float]:
        """Derivatives of the constraint in ``x_k`` and ``mu``, to second order.

        Gradient in ``x_k``, derivative in ``mu``, Hessian in ``x_k``, mixed derivative and second
        derivative in ``mu``.
        """
        size = loc.size
        if self.D0 is not None and self.D1 is not None:
            return (
                self.D0 + mu * self.D1,
                float(self.D1 @ loc),
                np.zeros((size, size)),
                self.D1.copy(),
                0.0,
            )
        g = np.array(
            [-2.0 * loc[0], -2.0 * loc[1], 2.0 * mu * mu * loc[2]]
            + ([-2.0 * mu * mu * loc[3]] if size == 4 else [])
        )
        H = np.diag([-2.0, -2.0, 2.0 * mu * mu] + ([-2.0 * mu * mu] if size == 4 else []))
        hmu = np.array([0.0, 0.0, 4.0 * mu * loc[2]] + ([-4.0 * mu * loc[3]] if size == 4 else []))
        m2 = float(loc[3]) ** 2 if size == 4 else 0.0
        return g, 2.0 * mu * (float(loc[2]) ** 2 - m2), H, hmu, 2.0 * (float(loc[2]) ** 2 - m2)


def limit_point(
    layout: Layout, x0: np.ndarray, mu0: float, scale: Scale
) -> tuple[float, np.ndarray] | None:
    """``(mu*, x*)`` refined from a distribution ``x0`` admissible at ``mu0``, or ``None``.

    Parameters
    ----------
    layout
        The problem's layout (exact cones or pyramids).
    x0
        Local coordinates ``(nx,)`` [N, N·m], admissible at ``mu0``.
    mu0
        Its friction level [-].
    scale
        Load and length scales of the tolerances.

    Returns
    -------
    The limit level [-] and distribution ``(nx,)``, or ``None`` where the point is not a
    non-degenerate KKT point (the caller keeps its least-norm answer).
    """
    if not 0.0 < mu0 < math.inf:
        return None
    rows = _pyramid_rows(layout)
    if rows is None and layout.cone.type != "exact":
        return None
    for apex_tol in APEX_TOLS:
        found = _newton(
            layout, np.asarray(x0[: layout.nx], dtype=float), mu0, scale, apex_tol, rows
        )
        if found is not None:
            return found
    return None


def _pyramid_rows(layout: Layout) -> dict[int, tuple[np.ndarray, np.ndarray]] | None:
    """Per atom ``(D0, D1)`` of its pyramid rows in scaled coordinates.

    Each row is normalised to the normal coefficient ``mu`` (then affine in ``mu``); ``None`` for
    exact cones or rows that are not affine.
    """
    if layout.cone.type != "pyramid":
        return None
    out = {}
    for k, a in enumerate(layout.atoms):

        def normalised(mu: float, torsion: float | None = a.torsion) -> np.ndarray:
            R = np.vstack([r.D for r in cone_rows(mu, torsion, layout.cone)])
            if torsion is not None:
                R[:, 3] *= torsion  # m = gamma F m~
            return R * (mu / R[:, 2])[:, None]

        r1, r2 = normalised(1.0), normalised(2.0)
        D1 = r2 - r1
        D0 = r1 - D1
        if not np.allclose(normalised(3.0), D0 + 3.0 * D1, rtol=1e-12, atol=1e-12):
            return None
        out[k] = (D0, D1)
    return out


def _newton(
    layout: Layout,
    x0: np.ndarray,
    mu0: float,
    scale: Scale,
    apex_tol: float,
    rows: dict[int, tuple[np.ndarray, np.ndarray]] | None,
) -> tuple[float, np.ndarray] | None:
    """:func:`limit_point` with the atoms below ``apex_tol`` of the load at the apex."""
    F, L = scale.F, scale.L
    nx = layout.nx
    sx = np.full(nx, F)  # variable scales: forces by F, torsional moments by gamma F
    for k, a in enumerate(layout.atoms):
        if a.torsion is not None:
            sx[layout.offsets[k] + 3] = a.torsion * F
    A, b, sign = _equalities(layout, x0, F, L)
    if A is None:
        return None
    A = A * sx
    z = x0 / sx
    active: list[_Constraint] = []
    idle: list[_Constraint] = []
    apex: list[tuple[int, int]] = []
    for k, a in enumerate(layout.atoms):
        loc = layout.local(k, z)
        size = float(np.linalg.norm(loc))
        if size <= apex_tol:
            apex.append((k, len(b)))
            row = np.zeros((a.size, nx))
            row[:, layout.offsets[k] : layout.offsets[k] + a.size] = np.eye(a.size)
            A, b = np.vstack([A, row]), np.r_[b, np.zeros(a.size)]
            continue
        if rows is None:
            cons = [_Constraint(k)]
            near = 2.0 * ACTIVE_RTOL * (mu0 * float(loc[2])) ** 2
        else:
            D0, D1 = rows[k]
            cons = [_Constraint(k, D0[j], D1[j]) for j in range(len(D0))]
            near = ACTIVE_RTOL * mu0 * size
        for c in cons:
            (active if c.value(loc, mu0) <= near else idle).append(c)
    if not active:
        return None
    n_eq = len(b)
    y, lam = _multipliers(layout, A, active, z, mu0)
    if y is None:
        return None
    with np.errstate(over="ignore", invalid="ignore"):  # (a diverging iterate: None below)
        system = functools.partial(_system, layout, A, b, active)
        found = _iterate(system, z, mu0, y, lam, nx, n_eq)
    if found is None:
        return None
    z, mu, y, lam, R, J = found
    if (
        float(np.abs(R).max()) > ACCEPT_RESIDUAL
        or not mu > 0.0
        or np.linalg.cond(J) > MAX_COND
        or np.any(lam <= 0.0)
    ):
        return None
    # a KKT point of the inequalities: bound and row multipliers of the right sign, an
    # apex atom's multiplier in the dual cone, inactive constraints still met
    if np.any(sign * y[: len(sign)] < -DUAL_TOL):
        return None
    for k, first in apex:
        if not _in_dual(-y[first : first + layout.atoms[k].size], mu, k, rows):
            return None
    for c in idle:
        if c.value(layout.local(c.k, z), mu) < 0.0:
            return None
    return mu, z * sx


def _iterate(
    system: Callable[..., tuple[np.ndarray, np.ndarray]],
    z: np.ndarray,
    mu: float,
    y: np.ndarray,
    lam: np.ndarray,
    nx: int,
    n_eq: int,
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`_newton`'s iteration from ``(z, mu, y, lam)``: the last point, ``R`` and ``J``.

    ``system(z, mu, y, lam)`` is :func:`_system` of the KKT system.  ``None`` where the
    iteration does not converge or diverges (:func:`_finite`).
    """
    best = math.inf
    for _ in range(MAX_NEWTON):
        found = _finite(system, z, mu, y, lam)
        if found is None:
            return None
        R, J = found
        res = float(np.abs(R).max())
        if res <= NEWTON_TOL or (res <= ACCEPT_RESIDUAL and res >= 0.5 * best):
            break  # converged, or stalled at rounding level
        best = min(best, res)
        try:
            step = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        z = z + step[:nx]
        mu = mu + float(step[nx])
        y = y + step[nx + 1 : nx + 1 + n_eq]
        lam = lam + step[nx + 1 + n_eq :]
    else:
        return None
    found = _finite(system, z, mu, y, lam)
    return None if found is None else (z, mu, y, lam, *found)


def _finite(
    system: Callable[..., tuple[np.ndarray, np.ndarray]],
    z: np.ndarray,
    mu: float,
    y: np.ndarray,
    lam: np.ndarray,
) -> tuple[np.ndarray, np.ndarray] | None:
    """``system(z, mu, y, lam)``, or ``None`` at a diverged iterate.

    Diverged: a residual or Jacobian entry is not finite, or a Python float overflows in a
    constraint's value.
    """
    try:
        R, J = system(z, mu, y, lam)
    except OverflowError:  # (float ** 2 of a diverged coordinate in _Constraint)
        return None
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(J))):
        return None
    return R, J


def _in_dual(
    nu: np.ndarray, mu: float, k: int, rows: dict[int, tuple[np.ndarray, np.ndarray]] | None
) -> bool:
    """Whether an apex multiplier ``nu`` (scaled) lies in the dual cone at ``mu``."""
    if rows is None:
        twist = float(nu[3]) ** 2 if nu.size == 4 else 0.0
        reach = math.sqrt(mu * mu * (float(nu[0]) ** 2 + float(nu[1]) ** 2) + twist)
        return reach <= float(nu[2]) + DUAL_TOL
    D0, D1 = rows[k]
    _, residual = nnls((D0 + mu * D1).T, nu)  # the dual cone: combinations of the rows
    return bool(residual <= DUAL_TOL * max(1.0, float(np.linalg.norm(nu))))


def _equalities(
    layout: Layout, x0: np.ndarray, F: float, L: float
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """Equilibrium rows (moments by ``L``) and the active bounds and linear rows, scaled by ``F``.

    ``(A, b, sign)`` with ``A x / F = b``; ``sign`` is 0 for equilibrium, +1 for an upper and -1 for
    a lower limit (the sign its multiplier must have); ``A`` is ``None`` if the rows are dependent.
    """
    rows = [layout.G[:3] / F, layout.G[3:] / (F * L)]
    rhs = [-layout.w[:3] / F, -layout.w[3:] / (F * L)]
    sign = [0.0] * 6
    fn = layout.normal_map @ x0
    for i, c in enumerate(layout.contacts):
        for bound, side in ((c.fn_min, -1.0), (c.fn_max, 1.0)):
            if (
                math.isfinite(bound)
                and abs(fn[i] - bound) <= LIMIT_TOL * F
                and (bound > 0.0 or side > 0.0)
            ):
                rows.append(layout.normal_map[i][None, :] / F)
                rhs.append(np.array([bound / F]))
                sign.append(side)
    M, lo, up = linear_rows(layout)
    if len(lo):
        v = M @ x0
        for j in range(len(lo)):
            norm = float(np.linalg.norm(M[j])) * F
            for bound, side in ((lo[j], -1.0), (up[j], 1.0)):
                if math.isfinite(bound) and abs(v[j] - bound) <= LIMIT_TOL * norm:
                    rows.append(M[j][None, :] / norm)
                    rhs.append(np.array([bound / norm]))
                    sign.append(side)
    A = np.vstack(rows)
    if np.linalg.matrix_rank(A) < A.shape[0]:
        return None, np.zeros(0), np.zeros(0)
    return A, np.concatenate(rhs), np.array(sign)


def _multipliers(
    layout: Layout, A: np.ndarray, active: list[_Constraint], z: np.ndarray, mu: float
) -> tuple[np.ndarray | None, np.ndarray]:
    """Least-squares ``(y, lambda)`` of the stationarity rows at ``(z, mu)``."""
    nx, n_eq = layout.nx, A.shape[0]
    K = np.zeros((nx + 1, n_eq + len(active)))
    K[:nx, :n_eq] = A.T
    for j, c in enumerate(active):
        o, size = layout.offsets[c.k], layout.atoms[c.k].size
        g, dmu, *_ = c.derivatives(layout.local(c.k, z), mu)
        K[o : o + size, n_eq + j] = -g
        K[nx, n_eq + j] = -dmu
    rhs = np.zeros(nx + 1)
    rhs[nx] = -1.0
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    if not np.all(np.isfinite(sol)):
        return None, np.zeros(0)
    return sol[:n_eq], sol[n_eq:]


def _system(
    layout: Layout,
    A: np.ndarray,
    b: np.ndarray,
    active: list[_Constraint],
    z: np.ndarray,
    mu: float,
    y: np.ndarray,
    lam: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """KKT residual and Jacobian in ``(z, mu, y, lambda)`` of ``min mu`` (see module)."""
    nx, n_eq, n_act = layout.nx, A.shape[0], len(active)
    n = nx + 1 + n_eq + n_act
    R = np.zeros(n)
    J = np.zeros((n, n))
    R[:nx] = A.T @ y
    R[nx] = 1.0
    R[nx + 1 : nx + 1 + n_eq] = A @ z - b
    J[:nx, nx + 1 : nx + 1 + n_eq] = A.T
    J[nx + 1 : nx + 1 + n_eq, :nx] = A
    for j, c in enumerate(active):
        o, size = layout.offsets[c.k], layout.atoms[c.k].size
        sl = slice(o, o + size)
        loc = layout.local(c.k, z)
        g, dmu, H, hmu, dmumu = c.derivatives(loc, mu)
        r = nx + 1 + n_eq + j
        R[sl] -= lam[j] * g
        R[nx] -= lam[j] * dmu
        R[r] = c.value(loc, mu)
        J[sl, sl] -= lam[j] * H
        J[sl, nx] -= lam[j] * hmu
        J[nx, sl] -= lam[j] * hmu
        J[nx, nx] -= lam[j] * dmumu
        J[sl, r] = -g
        J[nx, r] = -dmu
        J[r, sl] = g
        J[r, nx] = dmu
    return R, J
