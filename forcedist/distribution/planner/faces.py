"""Faces that cdd's floating-point redundancy removal dropped, found and put back.

``cdd.matrix_canonicalize`` removes the rows it finds redundant by LPs in floating point;
a face that is nearly, but not, redundant can go with them, and the faces left then hold
wrenches outside the set (a planner would trust them).  Each dropped row is tested here by
one LP over the rows kept (HiGHS, through scipy): where a point of the kept set, in a box
about the generators, violates the row by more than :data:`DROPPED_RTOL` of the box, the
row is put back (docs/design.md §36).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linprog

DROPPED_RTOL = 1e-9
"""A dropped row violated by more than this fraction of ``|a| box`` inside the kept rows'
set is not redundant: it is put back."""

_HIGHS: Any = {  # (scipy-stubs types it as its own TypedDict)
    "primal_feasibility_tolerance": 1e-10,
    "dual_feasibility_tolerance": 1e-10,
}
"""HiGHS's tolerances for these LPs: its defaults (1e-7) let the minimum come out above the
true one by about 1e-7 of the box, which would hide violations 100 times DROPPED_RTOL."""


def restore_dropped(
    before: np.ndarray,
    before_lin: set[int],
    arr: np.ndarray,
    ineq: np.ndarray,
    lin: list[int],
    box: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Cdd's canonical rows ``arr`` with every row it dropped from ``before`` wrongly put back.

    Parameters
    ----------
    before
        cdd's rows ``[b, a]`` (``b + a·w >= 0``) before its redundancy removal, ``(r0, 7)``;
        ``before_lin`` the indices of its equalities.
    arr, ineq, lin
        The rows after it, ``(r, 7)``, and the indices of its inequalities and equalities.
    box
        A bound on the generators' coordinates (scaled space): the LPs run in
        ``[-box, box]⁶``.

    Returns
    -------
    tuple
        The rows ``(r + k, 7)`` and the inequalities' indices, ``k`` rows put back.
    """
    kept = [arr[i] for i in ineq] + [arr[i] for i in lin] + [-arr[i] for i in lin]
    K = np.array(kept, dtype=float).reshape(-1, before.shape[1])
    unit = K / np.maximum(np.linalg.norm(K, axis=1), 1e-300)[:, None]
    candidates = []
    for i, row in enumerate(before):
        candidates += [row, -row] if i in before_lin else [row]
    back = []
    reach = 1.0 + np.sqrt(before.shape[1] - 1) * box  # |(1, w)| in the box
    for row in candidates:
        size = float(np.linalg.norm(row[1:]))
        if size == 0.0:
            continue
        norm = float(np.linalg.norm(row))
        r = row / norm
        # kept, up to scale, to well within the tolerance: a unit row ``u`` kept holds
        # ``r·(1, w) >= -|r - u| reach`` on the kept set (an angle test, 1 - cos <= 1e-12,
        # would let faces 1e-6 rad from a kept one, violated by 1e-6 of the box, escape)
        if len(unit) and float(np.min(np.linalg.norm(unit - r, axis=1))) * reach <= (
            0.1 * DROPPED_RTOL * size / norm * box
        ):
            continue
        if not _redundant(row, arr, ineq, lin, box):
            back.append(row)
    if not back:
        return arr, ineq
    out = np.vstack([arr, np.array(back)])
    return out, np.r_[ineq, np.arange(len(arr), len(out))].astype(int)


def _redundant(
    row: np.ndarray, arr: np.ndarray, ineq: np.ndarray, lin: list[int], box: float
) -> bool:
    """Whether ``b + a·w >= 0`` holds (to :data:`DROPPED_RTOL`) on the kept rows' set in the box.

    An LP that does not solve counts as "not redundant": the row is kept, which is safe.
    """
    n = arr.shape[1] - 1
    A_ub = -arr[ineq, 1:] if len(ineq) else None
    b_ub = arr[ineq, 0] if len(ineq) else None
    A_eq = arr[lin, 1:] if lin else None
    b_eq = -arr[lin, 0] if lin else None
    res = linprog(
        row[1:],
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=b_eq,
        bounds=[(-box, box)] * n,
        method="highs",
        options=_HIGHS,
    )
    if res.status != 0:
        return False
    return bool(row[0] + res.fun >= -DROPPED_RTOL * float(np.linalg.norm(row[1:])) * box)


INSIDE_RTOL = 1e-8
"""A generator of the faces' own set must be a combination of the given generators to this
fraction of its size (vertices: of ``max(1, |v|)``), else the faces are refused."""


def outside_generator(cdd: Any, arr: np.ndarray, lin: list[int], V: np.ndarray) -> float | None:
    """How far the faces' own set leaves ``conv(points) + cone(rays)`` (0 if not at all).

    The faces ``arr`` (cdd rows ``[b, a]``, equalities ``lin``) are enumerated into their
    vertices and rays by cdd, and each is written as a combination of the generator rows
    ``V`` (``[1, p]`` point, ``[0, r]`` ray) by one LP (HiGHS), after a match to a given
    generator is tried.  Returns the largest relative residual met (``inf`` where an LP
    fails), or ``None`` where cdd cannot enumerate the faces: the faces are too loose where
    it is large, as where cdd's double description lost a face (docs/design.md §36).
    """
    H = cdd.matrix_from_array(arr.tolist(), rep_type=cdd.RepType.INEQUALITY)
    H.lin_set = frozenset(lin)
    try:
        G = cdd.copy_generators(cdd.polyhedron_from_matrix(H))
    except RuntimeError:  # (the bounded grasp's 338 faces: "numerical inconsistency")
        return None
    g = np.array(G.array, dtype=float).reshape(-1, arr.shape[1])
    rows = [g[i] for i in range(len(g))]
    rows += [-g[i] for i in sorted(G.lin_set)]
    pts, rays = V[V[:, 0] != 0.0, 1:], V[V[:, 0] == 0.0, 1:]
    upts = rays / np.maximum(np.linalg.norm(rays, axis=1), 1e-300)[:, None]
    worst = 0.0
    for row in rows:
        x = row[1:] / row[0] if row[0] != 0.0 else row[1:]
        size = max(1.0, float(np.linalg.norm(x))) if row[0] != 0.0 else float(np.linalg.norm(x))
        if size == 0.0:
            continue
        near = pts - x if row[0] != 0.0 else upts - x / size  # (a given generator?)
        tol = INSIDE_RTOL * (size if row[0] != 0.0 else 1.0)
        if len(near) and float(np.min(np.linalg.norm(near, axis=1))) <= tol:
            continue
        worst = max(worst, _residual(x, row[0] != 0.0, pts, rays) / size)
    return worst


def _residual(x: np.ndarray, point: bool, pts: np.ndarray, rays: np.ndarray) -> float:
    """The residual ``min |x - (P^T l + R^T m)|_1`` over ``l, m >= 0``.

    With ``sum l = 1`` for a point, ``l = 0`` for a ray.
    """
    n = len(x)
    P = pts if point else np.zeros((0, n))
    A = np.hstack([P.T, rays.T, np.eye(n), -np.eye(n)])
    c = np.r_[np.zeros(len(P) + len(rays)), np.ones(2 * n)]
    A_eq, b_eq = A, x
    if point:
        A_eq = np.vstack([A, np.r_[np.ones(len(P)), np.zeros(len(rays) + 2 * n)]])
        b_eq = np.r_[x, 1.0]
    res = linprog(c, A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs", options=_HIGHS)
    return float(res.fun) if res.status == 0 and res.fun is not None else float("inf")
