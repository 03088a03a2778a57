"""The closed form's one-product test, compiled (docs/design.md §30.3 and §30.8).

The same tests, in the same order, as the Python route of
:meth:`forcedist.distribution.solver.ClosedFormKernel.solve` on its ``_Fused`` form: the
products ``x = Kn w`` and ``Y = S x``, every tested cone against the rounding-safe
threshold, then the balance test and the gate's residual tests.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .codes import ACCEPT, CLEAR_MISS, UNDECIDED

N_PARAMS = 16
"""Entries of :func:`fused_test`'s ``prm`` (see there)."""


@kernel
def fused_test(
    Kn: np.ndarray, S: np.ndarray, w: np.ndarray, prm: np.ndarray
) -> tuple[int, np.ndarray, np.ndarray]:
    """Test the least-norm point of load ``w`` (6,) [N, N·m]: ``(code, x, Y)``.

    ``Kn`` (nx, 6) maps the load to ``x``; ``S`` (6 + 3 m + 3 n, nx) stacks ``G``, each
    tested cone's first and second tail row and its head row (the program's ``k`` cones,
    then the gate's), then the force map, and ``Y = S x``.  ``prm`` (:data:`N_PARAMS`,):
    ``m``, ``k``, the program's and the gate's tail factors, the threshold's ``E`` and
    ``C``, ``clear``, the balance test's relative tolerance and ``||G||`` bound, then the
    gate's ``length`` [m], ``implied`` [N], ``g``, ``gf``, ``gm``, ``GATE_RTOL`` and
    ``QUICK_SLACK``.  ``||x||`` is computed as a sum of squares, as the Python tests' own
    ``sqrt(x @ x)`` (relative error below ``(nv/2 + 1) eps``, which ``E``, ``C`` and
    ``QUICK_SLACK`` allow for); the tests take it rounded up by ``1e-14`` on top.
    """
    nv = Kn.shape[0]
    x = np.empty(nv)
    xx = 0.0
    for i in range(nv):
        s = 0.0
        for j in range(6):
            s += Kn[i, j] * w[j]
        x[i] = s
        xx += s * s
    rows = S.shape[0]
    Y = np.empty(rows)
    for r in range(rows):
        s = 0.0
        for i in range(nv):
            s += S[r, i] * x[i]
        Y[r] = s
    X = math.sqrt(xx)
    m, k = int(prm[0]), int(prm[1])
    c, cg, E, C, clear = prm[2], prm[3], prm[4], prm[5], prm[6]
    thr = E + C * X * (1.0 + 1e-14)
    for a in range(m):
        t1, t2, h = Y[6 + 3 * a], Y[7 + 3 * a], Y[8 + 3 * a]
        if a < k:  # the program's cones (rounding-safe, §30.3)
            slack = h - math.hypot(t1, t2) * c
            if not slack >= thr:
                if slack < thr - clear * X:
                    return CLEAR_MISS, x, Y
                return UNDECIDED, x, Y
        elif not h - math.hypot(t1, t2) * cg >= thr:  # the gate's
            return UNDECIDED, x, Y
    rf = rm = wf = wm = 0.0
    for j in range(3):
        r = Y[j] + w[j]
        rf += r * r
        wf += w[j] * w[j]
        r = Y[3 + j] + w[3 + j]
        rm += r * r
        wm += w[3 + j] * w[3 + j]
    if not math.sqrt(rf + rm) <= prm[7] * (math.sqrt(wf + wm) + prm[8] * X):
        return UNDECIDED, x, Y
    L, implied, g, gf, gm, gate_rtol, quick = (
        prm[9],
        prm[10],
        prm[11],
        prm[12],
        prm[13],
        prm[14],
        prm[15],
    )
    F = max(math.sqrt(wf), math.sqrt(wm) / L, implied)
    if not (math.isfinite(F) and F > 0.0):
        return UNDECIDED, x, Y
    size = X * (1.0 + 1e-14) * (1.0 + quick)
    tol = gate_rtol * F * (1.0 - quick)
    if not math.sqrt(rf) + 2.0 * g * (math.sqrt(wf) + gf * size) <= tol:
        return UNDECIDED, x, Y
    if not math.sqrt(rm) + 2.0 * g * (math.sqrt(wm) + gm * size) <= tol * L:
        return UNDECIDED, x, Y
    return ACCEPT, x, Y
