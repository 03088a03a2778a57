"""The dual Newton iteration of one load, compiled (docs/design.md §30.7 and §30.8).

The method of :func:`forcedist.dual_newton.solve_one` step for step: the projection of
``v(λ) = -W⁻¹ Gᵀ λ / 2`` atom by atom onto its friction cone, the 6 x 6 Newton step
(here by a Cholesky factorisation written out), the residual and Armijo line search, the
Levenberg-Marquardt retries and the final certificate (dual cones, complementarity).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .codes import CERTIFIED, REFUSED, SINGULAR

N_PARAMS = 12
"""Entries of :func:`newton_one`'s ``prm`` (see there)."""


@kernel
def _project(
    Gva: np.ndarray,
    Gw: np.ndarray,
    atoms: np.ndarray,
    lam: np.ndarray,
    w: np.ndarray,
    V: np.ndarray,
    X: np.ndarray,
    J: np.ndarray,
) -> tuple[np.ndarray, float, float, float, bool]:
    """Fill ``V``, ``X``, ``J`` at ``λ``; return ``(g, p, ||g||, ||x||, inside)``."""
    nv = Gva.shape[0]
    for i in range(nv):
        V[i] = Gva[i, 0] * lam[0]
        for j in range(1, 6):
            V[i] += Gva[i, j] * lam[j]
    p = xx = 0.0
    inside = True
    for a in range(atoms.shape[0]):
        mu, k1, c, mm = atoms[a, 0], atoms[a, 1], atoms[a, 2], atoms[a, 3]
        t1, t2, n = V[3 * a], V[3 * a + 1], V[3 * a + 2]
        s = math.hypot(t1, t2)
        o = 6 * a
        if s <= mu * n:  # inside: x = v, J = I
            X[3 * a], X[3 * a + 1], X[3 * a + 2] = t1, t2, n
            J[o], J[o + 1], J[o + 2], J[o + 3], J[o + 4], J[o + 5] = 1.0, 1.0, 1.0, 0.0, 0.0, 0.0
            q = t1 * t1 + t2 * t2 + n * n
            p += c * q
            xx += q
        elif mu * s <= -n:  # in the polar cone: x = 0, J = 0
            X[3 * a] = X[3 * a + 1] = X[3 * a + 2] = 0.0
            for e in range(6):
                J[o + e] = 0.0
            inside = False
        else:  # the boundary ray (s > 0 here)
            inside = False
            beta = (mu * s + n) * k1
            u1, u2 = t1 / s, t2 / s
            bm = beta * mu
            X[3 * a], X[3 * a + 1], X[3 * a + 2] = bm * u1, bm * u2, beta
            q = bm * bm + beta * beta
            p += c * q
            xx += q
            k2 = bm / s
            a1, a2 = mu * u1, mu * u2
            J[o] = k1 * a1 * a1 + k2 * (1.0 - u1 * u1)
            J[o + 1] = k1 * a2 * a2 + k2 * (1.0 - u2 * u2)
            J[o + 2] = k1
            J[o + 3] = (k1 * mm - k2) * u1 * u2
            J[o + 4] = k1 * a1
            J[o + 5] = k1 * a2
    g = np.empty(6)
    gg = 0.0
    for r in range(6):
        s = 0.0
        for i in range(nv):
            s += Gw[r, i] * X[i]
        s += w[r]
        g[r] = s
        gg += s * s
    return g, p, math.sqrt(gg), math.sqrt(xx), inside


@kernel
def _step(Q: np.ndarray, J: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, bool]:
    """Solve ``H step = g`` with ``H = (Q J)`` (6, 6) by Cholesky: ``(step, ok)``."""
    H = np.empty((6, 6))
    for r in range(36):
        s = 0.0
        for i in range(J.shape[0]):
            s += Q[r, i] * J[i]
        H[r // 6, r % 6] = s
    L = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            s = H[i, j]
            for t in range(j):
                s -= L[i, t] * L[j, t]
            if i == j:
                if not s > 0.0 or not math.isfinite(s):
                    return g, False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(6)
    for i in range(6):
        s = g[i]
        for t in range(i):
            s -= L[i, t] * y[t]
        y[i] = s / L[i, i]
    step = np.empty(6)
    for i in range(5, -1, -1):
        s = y[i]
        for t in range(i + 1, 6):
            s -= L[t, i] * step[t]
        step[i] = s / L[i, i]
    return step, True


@kernel
def newton_one(
    Gva: np.ndarray,
    Gw: np.ndarray,
    Q: np.ndarray,
    atoms: np.ndarray,
    w: np.ndarray,
    lam0: np.ndarray,
    prm: np.ndarray,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, int, float]:
    """Dual Newton on load ``w`` (6,) from ``lam0`` (6,): ``(code, x, λ, g, iterations, gap)``.

    ``Gva`` (3 m, 6) maps ``λ`` to ``v``; ``Gw`` (6, 3 m) is ``G``; ``Q`` (36, 6 m + 1) the
    Hessian's products with the regularisation's column last; ``atoms`` (m, 4) each
    atom's ``mu``, ``1 / (1 + mu²)``, weight ``c`` and ``mu²``.  ``prm``
    (:data:`N_PARAMS`,): the floor of ``H``'s diagonal, ``||G||``, ``λ`` per unit load,
    ``H``'s scale, the stopping tolerance, the iteration limit, the divergence factor,
    Armijo's constant, the first and largest Levenberg-Marquardt terms, and the dual cone
    and complementarity tolerances.
    """
    floor, norm_G, lam_unit, h_scale, rtol = prm[0], prm[1], prm[2], prm[3], prm[4]
    max_iter, diverged, armijo, lm, lm_max = int(prm[5]), prm[6], prm[7], prm[8], prm[9]
    dual_rtol, gap_rtol = prm[10], prm[11]
    nv = Gva.shape[0]
    m = atoms.shape[0]
    V, X, J = np.empty(nv), np.empty(nv), np.empty(6 * m + 1)
    Vt, Xt, Jt = np.empty(nv), np.empty(nv), np.empty(6 * m + 1)
    wn = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2 + w[3] ** 2 + w[4] ** 2 + w[5] ** 2)
    lam = lam0.copy()
    lam_top = math.sqrt(np.dot(lam, lam)) + lam_unit * wn + 1e-300
    g, p, res, xx, _ = _project(Gva, Gw, atoms, lam, w, V, X, J)
    top2 = (diverged * lam_top) ** 2
    reg = 0.0
    it = 0
    while True:
        scale = wn + norm_G * xx
        if res <= rtol * scale:
            break
        if it >= max_iter or not math.isfinite(res):
            return REFUSED, X, lam, g, it, 0.0
        if it >= 4 and np.dot(lam, lam) > top2:
            return REFUSED, X, lam, g, it, 0.0  # an unbounded dual: most likely infeasible
        it += 1
        rel = min(1.0, res / scale) if scale > 0.0 else 1.0
        J[6 * m] = floor + reg * h_scale * rel + 1e-300
        step, ok = _step(Q, J, g)
        if not ok:
            return SINGULAR, X, lam, g, it, 0.0
        slope = math.nan  # (g·step, needed only when the residual does not fall)
        t = 1.0
        accepted = False
        for _ls in range(30):
            trial = lam + step if t == 1.0 else lam + t * step
            gt, pt, rt, xt, _ = _project(Gva, Gw, atoms, trial, w, Vt, Xt, Jt)
            good = rt <= (1.0 - armijo * t) * res  # (a falling residual, or Armijo on φ)
            if not good:
                if slope != slope:
                    slope = np.dot(g, step)
                phi = np.dot(lam, w) - p
                good = np.dot(trial, w) - pt >= phi + armijo * t * slope - 1e-14 * (abs(phi) + 1.0)
            if good:
                lam, g, p, res, xx = trial, gt, pt, rt, xt
                V, Vt = Vt, V
                X, Xt = Xt, X
                J, Jt = Jt, J
                accepted = True
                break
            t *= 0.5
        if accepted:
            reg *= 0.1
        else:  # no halving was acceptable: retry with a (larger) Levenberg-Marquardt term
            reg = max(10.0 * reg, lm)
            if reg > lm_max:
                return REFUSED, X, lam, g, it, 0.0
    # certify: the dual cones and complementarity (equilibrium: above)
    xz = 0.0
    p = 0.0
    for a in range(m):
        mu, c = atoms[a, 0], atoms[a, 2]
        x1, x2, x3 = X[3 * a], X[3 * a + 1], X[3 * a + 2]
        c2 = 2.0 * c
        z1, z2, z3 = c2 * (x1 - V[3 * a]), c2 * (x2 - V[3 * a + 1]), c2 * (x3 - V[3 * a + 2])
        xq = x1 * x1 + x2 * x2 + x3 * x3
        zsize = math.sqrt(z1 * z1 + z2 * z2 + z3 * z3) + c2 * math.sqrt(xq)
        if not mu * math.hypot(z1, z2) <= z3 + dual_rtol * (zsize + 1e-300):
            return REFUSED, X, lam, g, it, 0.0
        xz += x1 * z1 + x2 * z2 + x3 * z3
        p += c * xq
    if not (p > 0.0 and math.isfinite(p)):
        return REFUSED, X, lam, g, it, 0.0
    gap = xz / p
    if not abs(gap) <= gap_rtol:
        return REFUSED, X, lam, g, it, gap
    for j in range(6):
        if not math.isfinite(lam[j]):
            return REFUSED, X, lam, g, it, gap
    return CERTIFIED, X, lam, g, it, gap
