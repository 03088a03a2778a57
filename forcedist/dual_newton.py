"""An exact batched solve of min_norm on exact cones: Newton on the dual (docs/design.md §30.4).

For ``min Σ c_k ||x_k||²`` over ``G x = -w`` with every atom ``x_k`` in its exact friction
cone ``K_k`` (point atoms), the dual function is
``φ(λ) = λ·w - Σ c_k ||Π_k(v_k)||²`` with ``v_k = -G_kᵀλ / (2 c_k)`` and ``Π_k`` the
projection onto ``K_k``: concave, continuously differentiable, its gradient
``w + G x(λ)`` with ``x_k(λ) = Π_k(v_k)``.  A maximiser balances the load, and then
``x(λ)`` and ``λ`` meet every KKT condition.  :class:`DualNewton` runs a semi-smooth
Newton method on ``∇φ = 0`` with a backtracking line search on ``φ``, over many loads at
once: six unknowns per problem, stacked 6 x 6 solves, every projection and Jacobian in
numpy.  :meth:`DualNewton.solve` reports per problem whether it converged and certified:
equilibrium residual, dual cones and the duality gap ``p(x) - φ(λ)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .kernels import CERTIFIED, SINGULAR, newton_one
from .layout import Layout

RESIDUAL_RTOL = 1e-12
"""Newton stops when ``||G x + w|| <= RESIDUAL_RTOL (||w|| + ||G|| ||x||)``."""
GAP_RTOL = 1e-12
"""A certified answer's complementarity ``Σ x_k·z_k`` (the duality gap less the residual's
part) is within this fraction of ``p(x)``: ``||x - x*||_W <= sqrt(GAP_RTOL p)``, 1e-6 of the
answer's own size (it is at rounding level by construction)."""
DUAL_RTOL = 1e-9
"""Each multiplier ``z_k = 2 c_k x_k + G_kᵀλ`` is within this fraction of its size of the
dual cone (it lies in it by construction, up to rounding)."""
MAX_ITER = 40
"""Newton iterations before a problem is given up (it then goes to the exact solver)."""
DIVERGED = 1e8
"""A problem whose ``||λ||`` passes ``DIVERGED`` times its start (plus a unit load's
``λ``) is given up: its dual is unbounded, the load most likely infeasible."""
CHUNK = 512
"""Loads per chunk: small products stay on one core (a threaded BLAS on a shared machine
costs more than it gains at this size) and in cache."""
ARMIJO = 1e-4
"""Sufficient increase of ``φ`` along a step, as a fraction of the first-order increase."""
LM = 1e-3
"""First Levenberg-Marquardt weight after a failed line search: the step then solves
``(H + LM h r I) Δ = ∇φ`` (``h`` the size of ``H`` with every atom inside its cone, ``r <= 1``
the relative residual), so that a singular ``H`` still gives a bounded ascent step."""
LM_MAX = 1e3
"""A problem whose weight would pass this (ten times per failed search) is given up."""


@dataclass
class NewtonResult:
    """What :meth:`DualNewton.solve` found for a batch of ``B`` loads.

    Attributes
    ----------
    X
        The distributions ``x(λ)``, shape ``(nx, B)`` (local coordinates [N]).
    lam
        The equilibrium multipliers ``λ`` (``∂ objective / ∂ w``), shape ``(6, B)``.
    certified
        Converged and certified (residual, dual cones, gap), shape ``(B,)``.
    iterations
        Newton iterations each problem took, shape ``(B,)``.
    gap
        Relative complementarity ``Σ x_k·z_k / p(x)``, shape ``(B,)``.
    """

    X: np.ndarray
    lam: np.ndarray
    certified: np.ndarray
    iterations: np.ndarray
    gap: np.ndarray


class DualNewton:
    """The batched dual Newton method of one layout (point atoms, exact cones).

    Internally the batch is the last axis and the coordinates are component-major
    (``(3, m, B)``: every tangential-1, then tangential-2, then normal coordinate), so that
    every projection step is a contiguous array operation.

    Parameters
    ----------
    G
        Dense grasp map ``(6, 3 m)`` (atom-major columns, as ``Layout.G``).
    c
        Each atom's weight ``c_k > 0`` (the objective is ``Σ c_k ||x_k||²``), shape ``(m,)``.
    mu
        Each atom's friction coefficient, finite and ``> 0``, shape ``(m,)``.
    """

    def __init__(self, G: np.ndarray, c: np.ndarray, mu: np.ndarray) -> None:
        m = len(c)
        self.m = m
        self.c = np.asarray(c, dtype=float)
        self.mu = np.asarray(mu, dtype=float)[:, None]  # (m, 1)
        G = np.asarray(G, dtype=float)
        self.G = G
        # component-major columns: Gc[:, j m + k] = G[:, 3 k + j]
        self.perm = (3 * np.arange(m)[None, :] + np.arange(3)[:, None]).ravel()
        Gc = np.ascontiguousarray(G[:, self.perm])
        self.Gc = Gc
        self.cw = np.tile(self.c, 3)[:, None]  # (3m, 1)
        self.Gv = np.ascontiguousarray(-Gc.T / (2.0 * self.cw))  # v = Gv @ λ, (3m, 6)
        sv_G = np.linalg.svd(G, compute_uv=False) if G.size else np.zeros(0)
        self.norm_G = float(sv_G.max()) if G.size else 0.0  # (= np.linalg.norm(G, 2))
        self.k1 = 1.0 / (1.0 + self.mu**2)  # (m, 1)
        # a λ per unit load: 2 ||(G W⁻¹ Gᵀ)⁺|| ~ 2 c / σ_min² (a scale for DIVERGED); with
        # one weight for every atom the singular values are G's over sqrt(c) (one SVD)
        if not G.size:
            sv = sv_G
        elif np.all(self.c == self.c[0]):
            sv = sv_G / math.sqrt(float(self.c[0]))
        else:
            sv = np.linalg.svd(G / np.sqrt(np.repeat(self.c, 3)), compute_uv=False)
        small = float(sv[-1]) if len(sv) and sv[-1] > 0 else 1.0
        self.lam_unit = 2.0 / small**2
        # H (36, B) = Q (36, 6 m) @ [J00; J11; J22; J01; J02; J12] (6 m, B):
        # Q's block (a, b) is g_ka g_kbᵀ / (2 c_k), symmetric pairs counted twice
        # (Q, made on first use: a single load's polish forms H from G directly)
        # the size of H with every atom inside its cone: tr(Σ G_k G_kᵀ / (2 c_k)) / 6
        self.h_scale = float(np.sum(G * G / (2.0 * np.repeat(self.c, 3)))) / 6.0

    @property
    def Q(self) -> np.ndarray:  # noqa: N802 (the method's own symbol)
        """The Hessian's products ``Q`` (36, 6 m) of :meth:`_hessian` (made on first use)."""
        Q = self.__dict__.get("_Q")
        if Q is None:
            Q = self.__dict__["_Q"] = _hessian_products(self.G, self.c)
        return Q

    def _hessian_column(self, J: np.ndarray) -> np.ndarray:
        """``H = Σ G_k J_k G_kᵀ / (2 c_k)`` (6, 6) of one load's ``J`` (6 m, 1), from ``G``.

        :meth:`_hessian`'s matrix to rounding, without its products ``Q`` (which cost more
        to make than a few such products): ``Y = [G_k / (2 c_k)] J_k`` atom by atom, then
        ``H = Y Gᵀ``.
        """
        m = self.m
        Gh = self.__dict__.get("_Gh")
        if Gh is None:  # G_k / (2 c_k), (6, m, 3)
            Gh = self.__dict__["_Gh"] = self.G.reshape(6, m, 3) / (2.0 * self.c)[None, :, None]
        j = J.reshape(6, m)
        Jk = np.empty((m, 3, 3))
        Jk[:, 0, 0], Jk[:, 1, 1], Jk[:, 2, 2] = j[0], j[1], j[2]
        Jk[:, 0, 1] = Jk[:, 1, 0] = j[3]
        Jk[:, 0, 2] = Jk[:, 2, 0] = j[4]
        Jk[:, 1, 2] = Jk[:, 2, 1] = j[5]
        Y = np.einsum("ika,kab->ikb", Gh, Jk).reshape(6, 3 * m)
        return Y @ self.G.T

    def with_mu(self, mu: np.ndarray) -> DualNewton:
        """The same method with other friction coefficients per atom (finite, ``> 0``).

        ``G``, the weights and the Hessian's products are shared (they do not depend on
        ``mu``): the margin's least-norm solve at a level re-uses them (docs/design.md §26).
        """
        other = DualNewton.__new__(DualNewton)
        other.__dict__.update(self.__dict__)
        other.mu = np.asarray(mu, dtype=float).reshape(-1, 1)
        other.k1 = 1.0 / (1.0 + other.mu**2)
        # solve_one's per-atom lists (small layouts) hold mu: the rest of them is shared
        if self.m <= ONE_ATOMS:
            other.__dict__["_one"] = _one_of(self).with_mu(other)
        else:
            other.__dict__.pop("_one", None)  # (solve_one runs the batched method)
        return other

    @classmethod
    def of(cls, layout: Layout) -> DualNewton | None:
        """The method for ``layout``'s ``min_norm`` program, or ``None`` where it does not apply.

        It applies when every atom is a point atom (three coordinates, no torsion) with an
        exact cone of finite ``mu > 0``, no contact has an ``fn_min > 0`` or a finite
        ``fn_max``, the problem has no linear force constraints and ``G`` is small enough to
        keep dense.
        """
        atoms = layout.atoms
        if (
            layout.cone.type != "exact"
            or not atoms
            or layout.nx != 3 * len(atoms)
            or layout.nx > 3000
            or bool(layout._soft.any())
            or layout.problem.constraints
        ):
            return None
        mu = np.array(layout.atom_mu)
        if not np.all(np.isfinite(mu) & (mu > 0.0)):
            return None
        lo, hi = layout.normal_bounds
        if (lo > 0.0).any() or (hi != math.inf).any():
            return None  # (fn_max is a float, never nan: finite unless +inf)
        wd = layout.weight_diagonal()
        c = wd[0::3]
        if not np.all(np.isfinite(c) & (c > 0.0)):
            return None
        G = layout.G
        Gd = np.asarray(G.toarray() if hasattr(G, "toarray") else G, dtype=float)
        return cls(Gd, c, mu)

    def projects_inside(self, lam: np.ndarray) -> bool:
        """Whether every atom's ``v_k(λ)`` lies in its cone, ``||v_t|| <= mu v_n``.

        There ``φ`` is the quadratic ``λ·w - λᵀ G W⁻¹ Gᵀ λ / 4`` near ``λ``, so the Newton
        step from ``λ`` (:meth:`solve_one`'s first, without its regularisation) lands on
        ``2 (G W⁻¹ Gᵀ)⁻¹ w`` and ``x`` on the weighted least-norm point (docs/design.md §30.7).
        """
        if self.m > ONE_ATOMS:
            V = (self.Gv @ np.asarray(lam, dtype=float)).reshape(3, self.m)
            return bool(np.all(np.hypot(V[0], V[1]) <= self.mu[:, 0] * V[2]))
        one = _one_of(self)
        v = iter(one.Gva.dot(lam).tolist())
        hypot = math.hypot
        for mu, t1, t2, n in zip(one.mu, v, v, v, strict=False):  # noqa: SIM110 (a loop: faster)
            if not hypot(t1, t2) <= mu * n:  # (_one_at's test; NaN is outside)
                return False
        return True

    def solve_one(
        self, w: np.ndarray, lam0: np.ndarray, compiled: bool = False
    ) -> OneResult | None:
        """One load, few numpy calls per iteration: the certified answer or ``None``.

        The method of :meth:`solve` for one load ``w`` [N, N·m] (6,) from multipliers
        ``lam0`` (6,) (the least-norm point's duals, or a previous answer's ``λ``): the
        projection runs atom by atom in Python, the 6 x 6 step by one LAPACK ``dposv``
        (least squares where ``H`` is singular).  Returned only when certified as in
        :meth:`solve` (equilibrium residual, dual cones, complementarity); ``None`` when
        it does not converge in :data:`ONE_MAX_ITER` iterations, the dual diverges (an
        infeasible load) or a check fails.  Layouts of more than :data:`ONE_ATOMS` atoms
        run :meth:`solve` on one column.  ``compiled``: run the iteration as
        :func:`forcedist.kernels.newton_one` (numba must be installed; docs/design.md §30.8).
        """
        if self.m > ONE_ATOMS:
            W = np.asarray(w, dtype=float)[:, None]
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                found = self._column(W, np.array(lam0, dtype=float).reshape(6, 1))
            if found is None:
                return None
            x, lam, iterations, gap = found
            return OneResult(x, lam, self.G @ x + w, iterations, gap)
        return solve_one(self, w, lam0, compiled)

    def _column(
        self, W: np.ndarray, lam: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int, float] | None:
        """:meth:`_iterate` of one load ``W`` (6, 1) from ``lam`` (6, 1), or ``None``.

        The same iteration, tests and certificate on the same ``(., 1)`` arrays, without the
        batch's bookkeeping (active sets, masks, per-problem weights); its Hessian is
        :meth:`_hessian_column` (equal to :meth:`_hessian`'s to rounding).  Returns the
        certified ``x`` (atom-major), ``λ`` (6,), the iterations and the relative
        complementarity.
        """
        wn = math.sqrt(float(np.einsum("ib,ib->b", W, W)[0]))
        lam_top = math.sqrt(float(np.einsum("ib,ib->b", lam, lam)[0])) + self.lam_unit * wn
        lam_top += 1e-300
        # (J, φ and the slope made only where a step or the line search reads them)
        X, g, _, parts = self._project(lam, W, False)
        phi0: float | None = None
        reg = 0.0
        iters = 0
        done = False
        eye = _EYE6
        gesv = _dgesv()
        while True:
            res = math.sqrt(float(np.einsum("ib,ib->b", g, g)[0]))
            scale = wn + self.norm_G * math.sqrt(float(np.einsum("ib,ib->b", X, X)[0]))
            if res <= RESIDUAL_RTOL * scale:
                done = True
                break
            size = math.sqrt(float(np.einsum("ib,ib->b", lam, lam)[0]))
            if not (iters < MAX_ITER and size <= DIVERGED * lam_top):
                return None
            iters += 1
            H = self._hessian_column(self._jacobian(*parts))
            tr = float(np.trace(H))
            rel = min(1.0, res / (scale if scale > 0.0 else 1.0))
            H += (1e-13 * tr + reg * self.h_scale * rel + 1e-300) * eye
            _, _, step, info = gesv(H, g)
            if info > 0:  # (np.linalg.solve: a singular H; least squares instead)
                step = np.linalg.lstsq(H, g[:, 0], rcond=None)[0][:, None]
            slope: float | None = None
            t = 1.0
            accepted = False
            for _ls in range(30):
                trial = lam + t * step
                Xt, gt, _, pa = self._project(trial, W, False)
                rt = math.sqrt(float(np.einsum("ib,ib->b", gt, gt)[0]))
                ok = rt <= (1.0 - ARMIJO * t) * res
                p1: float | None = None
                if not ok:  # Armijo on φ (as _iterate's test, the other half)
                    if phi0 is None:
                        phi0 = float(self._phi(lam, W, X)[0])
                    if slope is None:
                        slope = float(np.einsum("ib,ib->b", g, step)[0])
                    p1 = float(self._phi(trial, W, Xt)[0])
                    ok = p1 >= phi0 + ARMIJO * t * slope - 1e-14 * (abs(phi0) + 1.0)
                if ok:
                    lam, X, g, phi0, parts = trial, Xt, gt, p1, pa
                    accepted = True
                    break
                t *= 0.5
            if accepted:
                reg *= 0.1
            else:  # a step no halving made acceptable: retry with a (larger) LM term
                reg = max(10.0 * reg, LM)
                if reg > LM_MAX:
                    return None
        if not done:
            return None
        m = self.m
        Z = 2.0 * self.cw * X + self.Gc.T @ lam  # z_k = 2 c_k x_k + G_kᵀλ, (3m, 1)
        Z3, X3 = Z.reshape(3, m, 1), X.reshape(3, m, 1)
        zsize = np.sqrt((Z3 * Z3).sum(axis=0)) + 2.0 * self.c[:, None] * np.sqrt(
            (X3 * X3).sum(axis=0)
        )
        if not np.all(self.mu * np.hypot(Z3[0], Z3[1]) <= Z3[2] + DUAL_RTOL * (zsize + 1e-300)):
            return None
        p = float(np.einsum("ib,ib->b", X * self.cw, X)[0])
        if not p > 0.0:
            return None
        gap = float(np.einsum("ib,ib->b", X, Z)[0]) / p
        if not abs(gap) <= GAP_RTOL:
            return None
        if not (np.isfinite(X).all() and np.isfinite(lam).all()):
            return None
        # atom-major: x[3 k + j] = X[j m + k] (the inverse of the component-major order)
        return X[:, 0].reshape(3, m).T.ravel(), lam[:, 0].copy(), iters, gap

    def _at(
        self, lam: np.ndarray, W: np.ndarray, jacobian: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """At multipliers ``λ`` (6, B): ``x(λ)`` (3m, B), ``∇φ`` (6, B), ``φ`` (B,), ``J``.

        ``x_k = Π_k(v_k)``: inside the cone ``v_k`` itself, in its polar cone 0, else the
        nearest point of the boundary ray ``β (mu u, 1)``, ``β = (mu s + n) / (1 + mu²)``
        (``s = ||v_t||``, ``u = v_t / s``).  ``J`` (6 m, B) stacks the projection's
        Jacobian entries ``J00, J11, J22, J01, J02, J12`` of every atom: the identity
        inside, 0 in the polar cone, ``a aᵀ / (1 + mu²) + (β mu / s) (I - u uᵀ)`` on the
        tangential block at the boundary (``a = (mu u, 1)``).
        """
        X, g, _, parts = self._project(lam, W, False)
        return X, g, self._phi(lam, W, X), (self._jacobian(*parts) if jacobian else None)

    def _phi(self, lam: np.ndarray, W: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``φ(λ)`` (B,) from ``x(λ)``: the expression of :meth:`_project`, bit for bit."""
        return np.einsum("ib,ib->b", lam, W) - np.einsum("ib,ib->b", X * self.cw, X)

    def _project(
        self, lam: np.ndarray, W: np.ndarray, with_phi: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple[np.ndarray, ...]]:
        """:meth:`_at` without ``J``: ``x(λ)``, ``∇φ``, ``φ`` and what :meth:`_jacobian` reads.

        ``φ`` is ``None`` unless ``with_phi``.
        """
        m, mu = self.m, self.mu
        V = (self.Gv @ lam).reshape(3, m, -1)
        t1, t2, n = V[0], V[1], V[2]
        s = np.hypot(t1, t2)
        inside = s <= mu * n
        polar = mu * s <= -n
        edge = ~(inside | polar)
        safe = np.where(edge, s, 1.0)
        beta = np.where(edge, (mu * s + n) * self.k1, 0.0)
        u1, u2 = t1 / safe, t2 / safe
        bm = beta * mu
        X = np.empty_like(V)
        X[0] = np.where(inside, t1, bm * u1)
        X[1] = np.where(inside, t2, bm * u2)
        X[2] = np.where(inside, n, beta)
        X = X.reshape(3 * m, -1)
        g = W + self.Gc @ X
        phi = self._phi(lam, W, X) if with_phi else None
        return X, g, phi, (inside, edge, safe, bm, u1, u2)

    def _jacobian(
        self,
        inside: np.ndarray,
        edge: np.ndarray,
        safe: np.ndarray,
        bm: np.ndarray,
        u1: np.ndarray,
        u2: np.ndarray,
    ) -> np.ndarray:
        """The ``J`` (6 m, B) of :meth:`_at` from its projection's intermediate arrays."""
        m, mu = self.m, self.mu
        ins = inside.astype(float)
        k1 = self.k1 * edge
        k2 = np.where(edge, bm / safe, 0.0)
        m2 = mu * mu
        a1, a2 = mu * u1, mu * u2
        J = np.empty((6, m, inside.shape[1]))
        J[0] = ins + k1 * a1 * a1 + k2 * (1.0 - u1 * u1)
        J[1] = ins + k1 * a2 * a2 + k2 * (1.0 - u2 * u2)
        J[2] = ins + k1
        J[3] = (k1 * m2 - k2) * u1 * u2
        J[4] = k1 * a1
        J[5] = k1 * a2
        return J.reshape(6 * m, -1)

    def _hessian(self, J: np.ndarray) -> np.ndarray:
        """``H = Σ G_k J_k G_kᵀ / (2 c_k)`` (B, 6, 6): minus the generalised Hessian of ``φ``."""
        return (self.Q @ J).T.reshape(-1, 6, 6)

    # ----- the method -----------------------------------------------------------------
    def solve(self, W: np.ndarray, lam0: np.ndarray) -> NewtonResult:
        """Maximise ``φ`` for every load (in chunks of :data:`CHUNK` loads).

        Parameters
        ----------
        W
            Loads ``w`` [N, N·m], shape ``(6, B)``.
        lam0
            Starting multipliers, shape ``(6, B)`` (the least-norm point's duals
            ``2 (G W⁻¹ Gᵀ)⁺ w``: its projection is the clipped least-norm point).
        """
        count = W.shape[1]
        size = max(64, min(CHUNK, 2048 // self.m))  # (the Hessian's product grows with m)
        if count <= size:
            return self._solve(W, lam0)
        parts = [
            self._solve(W[:, k : k + size], lam0[:, k : k + size]) for k in range(0, count, size)
        ]
        return NewtonResult(
            np.concatenate([r.X for r in parts], axis=1),
            np.concatenate([r.lam for r in parts], axis=1),
            np.concatenate([r.certified for r in parts]),
            np.concatenate([r.iterations for r in parts]),
            np.concatenate([r.gap for r in parts]),
        )

    def _solve(self, W: np.ndarray, lam0: np.ndarray) -> NewtonResult:
        """:meth:`solve` of one chunk (an infeasible load's ``λ`` diverges: not certified)."""
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._iterate(W, lam0)

    def _iterate(self, W: np.ndarray, lam0: np.ndarray) -> NewtonResult:
        W = np.ascontiguousarray(W, dtype=float)
        lam = np.array(lam0, dtype=float)
        B = W.shape[1]
        iters = np.zeros(B, dtype=int)
        done = np.zeros(B, dtype=bool)
        failed = np.zeros(B, dtype=bool)
        reg = np.zeros(B)  # each problem's Levenberg-Marquardt weight (0: plain Newton)
        wn = np.sqrt(np.einsum("ib,ib->b", W, W))
        lam_top = np.sqrt(np.einsum("ib,ib->b", lam, lam)) + self.lam_unit * wn + 1e-300
        act = np.arange(B)
        X, g, phi, J = self._at(lam, W, True)
        X = np.array(X)
        eye = np.eye(6)
        for _ in range(MAX_ITER + 1):
            if not act.size or J is None:
                break
            res = np.sqrt(np.einsum("ib,ib->b", g, g))
            Xa = X[:, act]
            scale = wn[act] + self.norm_G * np.sqrt(np.einsum("ib,ib->b", Xa, Xa))
            conv = res <= RESIDUAL_RTOL * scale
            done[act[conv]] = True
            # an unbounded dual (an infeasible load) grows λ without end: stop it early
            size = np.sqrt(np.einsum("ib,ib->b", lam[:, act], lam[:, act]))
            keep = ~conv & (iters[act] < MAX_ITER) & (size <= DIVERGED * lam_top[act])
            failed[act[~conv & ~keep]] = True
            scale_a = scale
            if not keep.all():
                act, g, phi, J, res = act[keep], g[:, keep], phi[keep], J[:, keep], res[keep]
                scale_a = scale[keep]
            if not act.size:
                break
            iters[act] += 1
            H = self._hessian(J)
            tr = np.trace(H, axis1=1, axis2=2)
            # after a failed line search a Levenberg-Marquardt term ~ the relative
            # residual: a singular H (atoms at the apex, in their polar cones) then still
            # gives a bounded ascent step; it vanishes with the residual
            rel = np.minimum(1.0, res / np.where(scale_a > 0.0, scale_a, 1.0))
            H += (1e-13 * tr + reg[act] * self.h_scale * rel + 1e-300)[:, None, None] * eye
            try:
                step = np.linalg.solve(H, g.T[..., None])[..., 0].T
            except np.linalg.LinAlgError:
                step = np.stack(
                    [np.linalg.lstsq(h, r, rcond=None)[0] for h, r in zip(H, g.T, strict=True)],
                    axis=1,
                )
            slope = np.einsum("ib,ib->b", g, step)
            lam_a = lam[:, act]
            Wa = W[:, act]
            t = 1.0
            todo = np.arange(act.size)
            new_g, new_phi, new_J = g, phi, J
            accepted = np.zeros(act.size, dtype=bool)
            for _ls in range(30):
                sub = todo.size < act.size
                trial = (lam_a[:, todo] if sub else lam_a) + t * (step[:, todo] if sub else step)
                Xt, gt, pt, Jt = self._at(trial, Wa[:, todo] if sub else Wa, True)
                if Jt is None:  # (never: the Jacobian was asked for)
                    break
                rt = np.sqrt(np.einsum("ib,ib->b", gt, gt))
                ph = phi[todo]
                ok = (pt >= ph + ARMIJO * t * slope[todo] - 1e-14 * (np.abs(ph) + 1.0)) | (
                    rt <= (1.0 - ARMIJO * t) * res[todo]
                )
                sel = todo[ok]
                cols = act[sel]
                lam[:, cols], X[:, cols] = trial[:, ok], Xt[:, ok]
                new_g[:, sel], new_phi[sel], new_J[:, sel] = gt[:, ok], pt[ok], Jt[:, ok]
                accepted[sel] = True
                todo = todo[~ok]
                if not todo.size:
                    break
                t *= 0.5
            # a step no halving made acceptable: retry with a (larger) LM term
            reg[act[accepted]] *= 0.1
            retry = act[~accepted]
            reg[retry] = np.maximum(10.0 * reg[retry], LM)
            failed[retry[reg[retry] > LM_MAX]] = True
            accepted |= reg[act] <= LM_MAX
            if not accepted.all():
                act = act[accepted]
                new_g, new_phi, new_J = new_g[:, accepted], new_phi[accepted], new_J[:, accepted]
            g, phi, J = new_g, new_phi, new_J
        # certify: equilibrium (done), the dual cones and complementarity
        m = self.m
        Z = 2.0 * self.cw * X + self.Gc.T @ lam  # z_k = 2 c_k x_k + G_kᵀλ, (3m, B)
        Z3, X3 = Z.reshape(3, m, B), X.reshape(3, m, B)
        zsize = np.sqrt((Z3 * Z3).sum(axis=0)) + 2.0 * self.c[:, None] * np.sqrt(
            (X3 * X3).sum(axis=0)
        )
        dual_ok = np.all(
            self.mu * np.hypot(Z3[0], Z3[1]) <= Z3[2] + DUAL_RTOL * (zsize + 1e-300), axis=0
        )
        p = np.einsum("ib,ib->b", X * self.cw, X)
        # p(x) - φ(λ) = Σ x_k·z_k - λ·(G x + w): the first part bounds the suboptimality
        gap = np.einsum("ib,ib->b", X, Z) / np.where(p > 0.0, p, 1.0)
        gap_ok = np.abs(gap) <= GAP_RTOL
        finite = np.all(np.isfinite(X), axis=0) & np.all(np.isfinite(lam), axis=0)
        certified = done & ~failed & dual_ok & gap_ok & finite & (p > 0.0)
        inv = np.empty_like(self.perm)
        inv[self.perm] = np.arange(3 * m)
        return NewtonResult(X[inv], lam, certified, iters, gap)


_EYE6 = np.eye(6)
_EYE6.flags.writeable = False

_PAIR_A = np.array([0, 1, 2, 0, 0, 1])
_PAIR_B = np.array([0, 1, 2, 1, 2, 2])
"""The pairs ``(a, b)`` of the Hessian's blocks ``J00, J11, J22, J01, J02, J12``."""


def _hessian_products(G: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``Q`` (36, 6 m) of :meth:`DualNewton._hessian`.

    Block ``(a, b)`` of atom ``k`` (column ``p m + k``, row ``6 i + j``) holds
    ``(g_ka,i g_kb,j) / (2 c_k)``, an off-diagonal block that plus its transpose.  All six
    blocks in one broadcast product, laid out as ``Q`` already (the entries of a loop over
    the blocks, operation for operation).
    """
    m = len(c)
    A = G.reshape(6, m, 3).transpose(0, 2, 1)  # A[i, a, k] = g_ka,i
    Q = np.multiply(A[:, None, _PAIR_A, :], A[None, :, _PAIR_B, :])  # (i, j, p, k)
    Q /= 2.0 * c
    Q[:, :, 3:] = Q[:, :, 3:] + Q.transpose(1, 0, 2, 3)[:, :, 3:]
    return Q.reshape(36, 6 * m)


ONE_RESIDUAL_RTOL = 1e-11
""":meth:`DualNewton.solve_one` stops when ``||G x + w|| <= ONE_RESIDUAL_RTOL (||w|| + ||G||
||x||)``: the closed form's balance test (``fastpath.RESIDUAL_RTOL``), so that ``x`` is
the exact optimum of a load within that of ``w``."""
ONE_MAX_ITER = 30
"""Newton iterations of :meth:`DualNewton.solve_one` before it gives the load up."""
ONE_ATOMS = 48
"""Up to this many atoms :meth:`DualNewton.solve_one` loops over them in Python (a few
numpy calls per iteration); beyond, it runs the batched method on one column."""


@dataclass
class OneResult:
    """A certified answer of :meth:`DualNewton.solve_one`.

    Attributes
    ----------
    x
        The distribution, atom-major local coordinates [N], shape ``(nx,)``.
    lam
        The equilibrium multipliers ``λ = ∂ objective / ∂ w``, shape ``(6,)``.
    residual
        ``G x + w``, shape ``(6,)``.
    iterations
        Newton iterations taken.
    gap
        Relative complementarity ``Σ x_k·z_k / p(x)``.
    x_list
        ``x`` as a list of Python floats where the method had it (``x.tolist()``), else
        ``None``.
    """

    x: np.ndarray
    lam: np.ndarray
    residual: np.ndarray
    iterations: int
    gap: float
    x_list: list[float] | None = None


class _One:
    """The per-atom arrays of :meth:`DualNewton.solve_one` (atom-major, as Python lists)."""

    def __init__(self, dn: DualNewton) -> None:
        m = dn.m
        self.Ga = np.ascontiguousarray(dn.G)  # (6, 3m), atom-major columns
        self.Gva = np.ascontiguousarray(-dn.G.T / (2.0 * np.repeat(dn.c, 3))[:, None])  # (3m, 6)
        self.mu = dn.mu[:, 0].tolist()
        self.k1 = dn.k1[:, 0].tolist()
        self.c = dn.c.tolist()
        self.m = m
        self.floor = 6e-13 * dn.h_scale  # >= 1e-13 tr(H): J_k <= I
        # [Q | I] with atom-major columns (J00, J11, J22, J01, J02, J12 of each atom in
        # turn): the regularisation enters H through one more entry of J
        order = (np.arange(6)[None, :] * m + np.arange(m)[:, None]).ravel()
        self.Q = np.ascontiguousarray(
            np.concatenate([dn.Q[:, order], np.eye(6).reshape(36, 1)], axis=1)
        )
        self.atoms = list(zip(self.mu, self.k1, self.c, [u * u for u in self.mu], strict=True))
        self.atom_array = np.array(self.atoms, dtype=float).reshape(m, 4)  # (the compiled route)
        self._params: np.ndarray | None = None
        # [G | I]: ``g = G x + w`` as one product of the list ``x + w`` (no array sum)
        self.Gw = np.ascontiguousarray(np.concatenate([dn.G, np.eye(6)], axis=1))
        # H + floor I with every atom inside (J = I each, no Levenberg-Marquardt term): the
        # same J, so the same product whatever the load; made on first use
        self.h_inside: np.ndarray | None = None

    def with_mu(self, dn: DualNewton) -> _One:
        """The lists of ``dn``, which is this one's method with other ``mu`` (``with_mu``).

        ``G``, the weights and the Hessian's products do not depend on ``mu``: shared.
        """
        other = _One.__new__(_One)
        other.__dict__.update(self.__dict__)
        other.mu = dn.mu[:, 0].tolist()
        other.k1 = dn.k1[:, 0].tolist()
        other.atoms = list(zip(other.mu, other.k1, self.c, [u * u for u in other.mu], strict=True))
        other.atom_array = np.array(other.atoms, dtype=float).reshape(self.m, 4)
        return other

    def params(self, dn: DualNewton) -> np.ndarray:
        """The constants of :func:`forcedist.kernels.newton_one` (``prm``), made on first use.

        (They do not depend on ``mu``: :meth:`with_mu`'s copy shares them.)
        """
        if self._params is None:
            self._params = np.array(
                [
                    self.floor,
                    dn.norm_G,
                    dn.lam_unit,
                    dn.h_scale,
                    ONE_RESIDUAL_RTOL,
                    ONE_MAX_ITER,
                    DIVERGED,
                    ARMIJO,
                    LM,
                    LM_MAX,
                    DUAL_RTOL,
                    GAP_RTOL,
                ]
            )
        return self._params


def _one_of(dn: DualNewton) -> _One:
    """``dn``'s :class:`_One`, made on first use (:meth:`DualNewton.with_mu` derives its own)."""
    one = dn.__dict__.get("_one")
    if one is None:
        one = dn.__dict__["_one"] = _One(dn)
    return one


_EYE = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
_ZERO3 = (0.0, 0.0, 0.0)
_ZERO6 = (0.0,) * 6


def _one_at(
    one: _One, lam: np.ndarray, w: list[float]
) -> tuple[list[float], list[float], np.ndarray, float, list[float], float, float, bool]:
    """The projection of :meth:`DualNewton._at`, atom by atom in Python (small layouts).

    ``w`` is the load as a list of six floats.  Returns ``v``, ``x(λ)`` (atom-major lists),
    ``∇φ = w + G x`` (6,), ``p(x) = Σ c_k ||x_k||²``, ``J`` (a list of 6 m entries, atom by
    atom, and a last one for the caller), ``||∇φ||``, ``||x||`` and whether every atom is
    inside its cone (``J_k = I`` each).  (``ndarray.dot`` rather than ``@``, and
    ``[G | I]`` times the list ``x + w``: a few numpy calls fewer.)
    """
    V = one.Gva.dot(lam).tolist()
    X: list[float] = []
    J: list[float] = []
    putx, putj = X.extend, J.extend
    p = xx = 0.0
    inside = True
    hypot = math.hypot
    v = iter(V)
    for (mu, k1, c, mm), t1, t2, n in zip(one.atoms, v, v, v, strict=False):
        s = hypot(t1, t2)
        if s <= mu * n:  # inside: x = v, J = I
            putx((t1, t2, n))
            putj(_EYE)
            q = t1 * t1 + t2 * t2 + n * n
            p += c * q
            xx += q
        elif mu * s <= -n:  # in the polar cone: x = 0, J = 0
            putx(_ZERO3)
            putj(_ZERO6)
            inside = False
        else:  # the boundary ray (s > 0 here)
            inside = False
            beta = (mu * s + n) * k1
            u1, u2 = t1 / s, t2 / s
            bm = beta * mu
            putx((bm * u1, bm * u2, beta))
            q = bm * bm + beta * beta
            p += c * q
            xx += q
            k2 = bm / s
            a1, a2 = mu * u1, mu * u2
            putj(
                (
                    k1 * a1 * a1 + k2 * (1.0 - u1 * u1),
                    k1 * a2 * a2 + k2 * (1.0 - u2 * u2),
                    k1,
                    (k1 * mm - k2) * u1 * u2,
                    k1 * a1,
                    k1 * a2,
                )
            )
    J.append(0.0)
    g = one.Gw.dot(X + w)
    return V, X, g, p, J, math.sqrt(g.dot(g)), math.sqrt(xx), inside


def _dposv() -> Any:
    from scipy.linalg import lapack

    return lapack.dposv


def _dgesv() -> Any:
    """LAPACK ``dgesv`` (the LU solve of ``np.linalg.solve``), imported on first use."""
    gesv = _DGESV[0]
    if gesv is None:
        from scipy.linalg import lapack

        gesv = _DGESV[0] = lapack.dgesv
    return gesv


_DGESV: list[Any] = [None]


def solve_one(
    dn: DualNewton, w: np.ndarray, lam0: np.ndarray, compiled: bool = False
) -> OneResult | None:
    """:meth:`DualNewton.solve_one` (see there)."""
    one = _one_of(dn)
    if compiled:
        decided, found = _compiled_one(dn, one, w, lam0)
        if decided:
            return found
    posv = _DPOSV[0]
    if posv is None:
        posv = _DPOSV[0] = _dposv()
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _iterate_one(dn, one, posv, np.asarray(w, dtype=float), lam0)


_DPOSV: list[Any] = [None]


def _compiled_one(
    dn: DualNewton, one: _One, w: np.ndarray, lam0: np.ndarray
) -> tuple[bool, OneResult | None]:
    """:func:`forcedist.kernels.newton_one` on one load: ``(decided, answer)``.

    Not decided where its Newton matrix was not positive definite: the Python iteration,
    which takes a least-squares step there, then runs from ``lam0``.
    """
    kernel = newton_one()
    W, start = np.asarray(w, dtype=float), np.asarray(lam0, dtype=float)  # (the kernel copies)
    code, x, lam, g, it, gap = kernel(
        one.Gva, one.Ga, one.Q, one.atom_array, W, start, one.params(dn)
    )
    if code == SINGULAR:
        return False, None
    return True, (OneResult(x, lam, g, int(it), float(gap)) if code == CERTIFIED else None)


def _iterate_one(
    dn: DualNewton, one: _One, posv: Any, w: np.ndarray, lam0: np.ndarray
) -> OneResult | None:
    wl = w.tolist()
    w0, w1, w2, w3, w4, w5 = wl
    wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4 + w5 * w5)
    lam = np.array(lam0, dtype=float)
    lam_top = math.sqrt(lam.dot(lam)) + dn.lam_unit * wn + 1e-300
    V, X, g, p, J, res, xx, inside = _one_at(one, lam, wl)
    Q, norm_G, floor = one.Q, dn.norm_G, one.floor
    top2 = (DIVERGED * lam_top) ** 2
    reg = 0.0
    it = 0
    while True:
        scale = wn + norm_G * xx
        if res <= ONE_RESIDUAL_RTOL * scale:
            break
        if it >= ONE_MAX_ITER or not math.isfinite(res):
            return None
        if it >= 4 and lam.dot(lam) > top2:
            return None  # an unbounded dual: most likely an infeasible load
        it += 1
        rel = min(1.0, res / scale) if scale > 0.0 else 1.0
        J[-1] = floor + reg * dn.h_scale * rel + 1e-300
        if inside and reg == 0.0:  # (J[-1] is then floor + 1e-300, whatever the load)
            H = one.h_inside  # (never written: dposv and lstsq work on copies)
            if H is None:
                H = one.h_inside = Q.dot(J).reshape(6, 6)
        else:
            H = Q.dot(J).reshape(6, 6)  # H + (floor + LM) I
        _, step, info = posv(H, g)
        if info != 0:
            step = np.linalg.lstsq(H, g, rcond=None)[0]
        slope = math.nan  # (g·step, needed only when the residual does not fall)
        t = 1.0
        accepted = False
        for _ls in range(30):
            trial = lam + step if t == 1.0 else lam + t * step
            Vt, Xt, gt, pt, Jt, rt, xt, it_in = _one_at(one, trial, wl)
            ok = rt <= (1.0 - ARMIJO * t) * res  # (a falling residual, or Armijo on φ)
            if not ok:
                if slope != slope:
                    slope = float(g.dot(step))
                phi = float(lam.dot(w)) - p
                ok = float(trial.dot(w)) - pt >= phi + ARMIJO * t * slope - 1e-14 * (abs(phi) + 1.0)
            if ok:
                lam, V, X, g, p, J, res, xx, inside = trial, Vt, Xt, gt, pt, Jt, rt, xt, it_in
                accepted = True
                break
            t *= 0.5
        if accepted:
            reg *= 0.1
        else:  # no halving was acceptable: retry with a (larger) Levenberg-Marquardt term
            reg = max(10.0 * reg, LM)
            if reg > LM_MAX:
                return None
    # certify: the dual cones and complementarity (equilibrium: above)
    xz = 0.0
    p = 0.0
    sqrt, hypot = math.sqrt, math.hypot
    xs, vs = iter(X), iter(V)
    for (mu, _, c, _), x1, x2, x3, v1, v2, v3 in zip(
        one.atoms, xs, xs, xs, vs, vs, vs, strict=False
    ):
        c2 = 2.0 * c
        z1, z2, z3 = c2 * (x1 - v1), c2 * (x2 - v2), c2 * (x3 - v3)
        xq = x1 * x1 + x2 * x2 + x3 * x3
        zsize = sqrt(z1 * z1 + z2 * z2 + z3 * z3) + c2 * sqrt(xq)
        if not mu * hypot(z1, z2) <= z3 + DUAL_RTOL * (zsize + 1e-300):
            return None
        xz += x1 * z1 + x2 * z2 + x3 * z3
        p += c * xq
    if not (p > 0.0 and math.isfinite(p)):
        return None
    gap = xz / p
    if not abs(gap) <= GAP_RTOL or not all(map(math.isfinite, lam.tolist())):
        return None
    return OneResult(np.array(X), lam, g, it, gap, X)
