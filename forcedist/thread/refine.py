"""Exact refinement of a contact found on the meshes (docs/design.md §33).

A local minimum-distance solve on each exact surface gives the point, the normal, the
depth and the kind (face, edge or line) of a contact near a guess.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from .contact import Pose, ThreadContact, _gradient
from .geometry import ThreadGeometry
from .queries import EXCLUDE

LINE_SPAN = math.radians(5.0)
"""A contact whose gap stays within ``LINE_TOL`` over ``±LINE_SPAN`` along the helix is a line."""
LINE_TOL = 2e-7


def refine(
    geo: ThreadGeometry,
    pose: Pose,
    guess: np.ndarray,
    guess_normal: np.ndarray | None = None,
) -> ThreadContact:
    """The exact contact near the world point ``guess`` at ``pose``.

    Two local solves, Nelder–Mead on surface parameters ``(r θ, z)``: the least nut gap over
    the exact bolt surface and the least bolt gap over the exact nut surface.  The smaller
    gives the point and minus it the depth; the normal is the gradient of the other solid's
    gap (central differences), into the bolt.  A point on a kink of its own surface makes an
    ``edge`` contact; a gap that stays flat along the helix a ``line`` contact.
    """
    P = geo.pitch
    xb0 = pose.inverse(guess)
    tb0 = np.array([math.atan2(xb0[1], xb0[0]), xb0[2]])
    tn0 = np.array([math.atan2(guess[1], guess[0]), guess[2]])
    rb, rn = max(math.hypot(xb0[0], xb0[1]), 1e-4), max(math.hypot(guess[0], guess[1]), 1e-4)

    reach = 0.5 * EXCLUDE * P  # stay near the guess: other contacts lie farther away

    def bolt_side(s: np.ndarray) -> float:
        th, z = s[0] * P / rb, s[1] * P
        z = min(max(z, 0.0), geo.length)
        x = pose.apply(geo.bolt_point(th, z))
        far = max(float(np.linalg.norm(x - guess)) - reach, 0.0)
        return float(geo.nut_gap(x)) + 1e3 * far

    def nut_side(s: np.ndarray) -> float:
        th, z = s[0] * P / rn, s[1] * P
        z = min(max(z, -geo.height), 0.0)
        x = geo.nut_point(th, z)
        far = max(float(np.linalg.norm(x - guess)) - reach, 0.0)
        return float(geo.bolt_gap(pose.inverse(x))) + 1e3 * far

    opts = {"xatol": 1e-7, "fatol": 1e-12, "maxiter": 400}
    sb0 = np.array([tb0[0] * rb / P, tb0[1] / P])
    sn0 = np.array([tn0[0] * rn / P, tn0[1] / P])
    best_b = minimize(  # type: ignore[call-overload]
        bolt_side, sb0, method="Nelder-Mead", options={**opts, "initial_simplex": _simplex(sb0)}
    )
    best_n = minimize(  # type: ignore[call-overload]
        nut_side, sn0, method="Nelder-Mead", options={**opts, "initial_simplex": _simplex(sn0)}
    )
    th_b, z_b = best_b.x[0] * P / rb, min(max(best_b.x[1] * P, 0.0), geo.length)
    th_n, z_n = best_n.x[0] * P / rn, min(max(best_n.x[1] * P, -geo.height), 0.0)
    xb = geo.bolt_point(th_b, z_b)
    xn = geo.nut_point(th_n, z_n)
    bf, b_edge = geo.bolt_feature(xb, 1e-8)
    nf, n_edge = geo.nut_feature(xn, 1e-8)
    on_bolt = best_b.fun <= best_n.fun
    gap = float(min(best_b.fun, best_n.fun))
    gb, scale_b = _gradient(geo.bolt_gap, xb)
    bolt_normal = -(pose.R @ gb)  # into the bolt
    if n_edge and not b_edge:
        # a nut edge (crest, crease, rim) on a bolt face: the bolt face's normal
        point, normal, kind, scale = xn, bolt_normal, "edge", scale_b
        on_bolt = False
    else:
        point = pose.apply(xb) if on_bolt else xn
        normal, scale = _gradient(geo.nut_gap, point)
        if not on_bolt:
            scale = scale_b
        kind = "edge" if (b_edge or n_edge) else "face"
        if b_edge and n_edge:
            both = normal + bolt_normal
            normal = both / max(float(np.linalg.norm(both)), 1e-300)
    # the gap functions are radial (or axial) differences: over |∇g| they are, to first
    # order, the Euclidean gap along the normal
    depth = -gap / max(scale, 1e-300)
    if kind == "face" and on_bolt and line_direction(geo, pose, th_b, z_b, gap) is not None:
        kind = "line"
    mesh_normal = normal if guess_normal is None else guess_normal
    return ThreadContact(point, normal, kind, bf, nf, depth, np.asarray(guess), mesh_normal)


def line_direction(
    geo: ThreadGeometry, pose: Pose, theta: float, z: float, gap: float
) -> float | None:
    """``dz/dθ`` of the bolt curve along which the gap stays flat, or ``None``.

    Tried along the helix (``dz/dθ = k L / 2π``: coaxial flanks) and the circle
    (``dz/dθ = 0``: a coaxial chamfer on the circular edge where the countersink cuts the
    nut crest): flat when the gap at ``±LINE_SPAN`` differs from ``gap`` by at most
    ``LINE_TOL``.
    """
    for slope in (geo.hand * geo.lead / (2 * math.pi), 0.0):
        flat = True
        for sgn in (-1.0, 1.0):
            th = theta + sgn * LINE_SPAN
            zz = min(max(z + sgn * slope * LINE_SPAN, 0.0), geo.length)
            value = float(geo.nut_gap(pose.apply(geo.bolt_point(th, zz))))
            flat = flat and abs(value - gap) <= LINE_TOL
        if flat:
            return slope
    return None


def _simplex(s0: np.ndarray) -> np.ndarray:
    h = 0.02
    return np.array([s0, s0 + np.array([h, 0.0]), s0 + np.array([0.0, h])])
