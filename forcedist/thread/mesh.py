"""Triangle meshes of the bolt and nut (trimesh) and their collision models (coal).

The surfaces are sampled on a helical grid ``(θ_i, u_j)``: ``N`` equal angular steps
(``N >= 360° / deflection``, so adjacent facet normals around the axis differ by at most the
stated angular deflection) and, in ``u``, the profile kinks of every pitch subdivided to at
most ``P/16`` (``P/64`` where the rows cross the chamfer or countersink).  Grid vertices
lie on the exact surfaces; vertices beyond the solid's end
faces are clamped onto them and merged, and the end faces are closed by fans.  The
chordal deviation (how far facet centres lie from the exact surface) is measured by
:func:`chordal_deviation`.  coal (the collision library that ships with Pinocchio) holds
each mesh as OBBRSS bounding-volume hierarchies: the nut as one, the bolt as one per cell
(about a pitch square, :class:`MeshCells`) so that a search can leave out the cells next
to its pivots without rebuilding a hierarchy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .._optional import optional_import
from .geometry import ThreadGeometry

FINE_ROWS = 64
"""Rows per pitch where the helical rows cross the chamfer or countersink."""
DEFLECTION_DEG = 0.5
"""Default angular deflection of the meshes [deg] (the issue's bound)."""
CELL_PITCHES = 1.0
"""Edge of the bolt mesh's cells [pitches]: axial bands and angular sectors of that arc at
the major radius."""


@dataclass(frozen=True)
class MeshCells:
    """A mesh split into cells, each with its own coal hierarchy.

    Attributes
    ----------
    models
        One coal ``BVHModelOBBRSS`` per cell, in the mesh's frame.
    faces
        The mesh facet ids of each cell (coal's triangle index ``i`` of cell ``k`` is facet
        ``faces[k][i]``).
    centres
        Centres of the cells' bounding spheres [m], shape ``(n, 3)``.
    radii
        Their radii [m], shape ``(n,)``: every vertex of a cell's facets lies within.
    points
        The vertices of each cell's facets [m], shapes ``(m_k, 3)``.
    """

    models: tuple[Any, ...]
    faces: tuple[np.ndarray, ...]
    centres: np.ndarray
    radii: np.ndarray
    points: tuple[np.ndarray, ...]

    def __len__(self) -> int:
        return len(self.models)


@dataclass(frozen=True)
class ThreadMesh:
    """One solid as a mesh and a coal model.

    Attributes
    ----------
    vertices
        Shape ``(nv, 3)`` [m], in the solid's own frame.
    faces
        Vertex indices, shape ``(nf, 3)``.
    cells
        The coal hierarchies (the whole nut as one cell; the bolt in cells of
        :data:`CELL_PITCHES`).
    deflection
        Angular step of the grid [rad].
    """

    vertices: np.ndarray
    faces: np.ndarray
    cells: MeshCells
    deflection: float

    @property
    def normals(self) -> np.ndarray:
        """Unit facet normals, shape ``(nf, 3)`` (orientation not guaranteed)."""
        v = self.vertices[self.faces]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _rows(geo: ThreadGeometry, z_lo: float, z_hi: float, zone: tuple[float, float]) -> np.ndarray:
    """The helical rows ``u_j`` covering ``[z_lo, z_hi]`` at every θ.

    The profile kinks of each pitch subdivided to ``<= P/16``, and rows ``P / FINE_ROWS`` apart
    where the rows cross ``zone`` (the chamfer or countersink, whose crease with the thread
    runs across the helical rows).
    """
    P = geo.pitch
    br = geo.breakpoints()
    pts: list[float] = []
    for a, b in zip(br, [*br[1:], P / 2], strict=True):
        k = max(1, math.ceil((b - a) / (P / 16) - 1e-9))
        pts.extend(a + (b - a) * np.arange(k) / k)
    per_pitch = np.array(pts)
    first = math.floor((z_lo - geo.lead) / P) - 1
    last = math.ceil((z_hi + geo.lead) / P) + 1
    u = np.concatenate([per_pitch + P * m for m in range(first, last + 1)])
    # u = z - k L θ/2π sweeps [z - L, z] (right hand) or [z, z + L] (left hand)
    lo = zone[0] - (geo.lead if geo.hand > 0 else 0.0) - P / 16
    hi = zone[1] + (0.0 if geo.hand > 0 else geo.lead) + P / 16
    step = P / FINE_ROWS
    fine = np.arange(math.floor(lo / step), math.ceil(hi / step) + 1) * step
    u = np.concatenate([u[(u < lo) | (u > hi)], fine, u[(u >= lo) & (u <= hi)]])
    u = np.unique(np.round(u / (P * 1e-9)) * (P * 1e-9))
    return u


def _zipper(left: np.ndarray, ul: np.ndarray, right: np.ndarray, ur: np.ndarray) -> np.ndarray:
    """Triangles of the strip between two sorted columns (vertex ids with coordinates ``u``)."""
    out = []
    i = j = 0
    while i < len(left) - 1 or j < len(right) - 1:
        if j >= len(right) - 1 or (i < len(left) - 1 and ul[i + 1] <= ur[j + 1]):
            out.append((left[i], right[j], left[i + 1]))
            i += 1
        else:
            out.append((left[i], right[j], right[j + 1]))
            j += 1
    return np.array(out, dtype=np.int64).reshape(-1, 3)


def _surface(
    geo: ThreadGeometry, radius, z_lo: float, z_hi: float, n_theta: int, zone: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Grid vertices and faces of a radial height field ``r = radius(θ, z)``.

    Returns vertices, faces, and the rings at ``z_lo`` and ``z_hi`` (vertex indices).
    """
    u = _rows(geo, z_lo, z_hi, zone)
    M = len(u)
    theta = 2 * math.pi * np.arange(n_theta) / n_theta
    TH, U = np.meshgrid(theta, u, indexing="ij")
    Z = np.clip(U + geo.hand * geo.lead * TH / (2 * math.pi), z_lo, z_hi)
    R = radius(TH, Z)
    verts = np.stack([R * np.cos(TH), R * np.sin(TH), Z], axis=-1).reshape(-1, 3)
    ids = np.arange(n_theta * M).reshape(n_theta, M)
    a, b = ids[:-1, :-1].ravel(), ids[1:, :-1].ravel()
    c, d = ids[1:, 1:].ravel(), ids[:-1, 1:].ravel()
    faces = [np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)]
    # the seam: column N-1 against column 0 seen from θ = 2π, where its rows are u - kL
    faces.append(_zipper(ids[-1], u, ids[0], u - geo.hand * geo.lead))
    lo = ids[np.arange(n_theta), np.argmin(Z, axis=1)]
    hi = ids[np.arange(n_theta), np.argmax(Z, axis=1)]
    return verts, np.concatenate(faces), lo, hi


def _fan(ring: np.ndarray, centre: int) -> np.ndarray:
    nxt = np.roll(ring, -1)
    return np.stack([ring, nxt, np.full_like(ring, centre)], axis=1)


def _band(inner: np.ndarray, outer: np.ndarray) -> np.ndarray:
    a, b = inner, np.roll(inner, -1)
    c, d = np.roll(outer, -1), outer
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _finish(
    verts: np.ndarray, faces: np.ndarray, deflection: float, cell: float | None = None
) -> ThreadMesh:
    """The cleaned mesh with its coal hierarchies (cells of edge ``cell`` [m], or one)."""
    with optional_import("trimesh", "thread meshes", extra="thread"):
        import trimesh
    mesh = trimesh.Trimesh(vertices=verts, faces=faces, process=True)  # merges clamped vertices
    mesh.update_faces(mesh.nondegenerate_faces(height=1e-12))
    mesh.remove_unreferenced_vertices()
    v = np.ascontiguousarray(mesh.vertices, dtype=float)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    return ThreadMesh(v, f, _cells(v, f, cell), deflection)


def _cells(v: np.ndarray, f: np.ndarray, cell: float | None) -> MeshCells:
    """Split the facets by their centres into axial bands and angular sectors of edge ``cell``.

    The end disks' fans (slivers from the rim to the axis) are cells of their own, by
    sector.  ``None``: one cell.  Each cell's coal ``BVHModelOBBRSS`` holds only its own vertices.
    """
    with optional_import("coal", "thread collision queries", extra="thread"):
        import coal  # type: ignore[import-untyped]
    if cell is None:
        key = np.zeros(len(f), dtype=np.int64)
    else:
        c = v[f].mean(axis=1)
        r_max = float(np.max(np.hypot(v[:, 0], v[:, 1])))
        n_sec = max(4, math.ceil(2 * math.pi * r_max / cell))
        sector = np.floor(np.arctan2(c[:, 1], c[:, 0]) % (2 * math.pi) / (2 * math.pi / n_sec))
        band = np.floor((c[:, 2] - float(np.min(v[:, 2]))) / cell).astype(np.int64)
        # the end fans (slivers to the axis) get cells of their own: -1 tip, -2 top
        fan = np.any(np.hypot(v[f][..., 0], v[f][..., 1]) < 1e-12, axis=1)
        band[fan] = np.where(c[fan, 2] < float(np.mean(v[:, 2])), -1, -2)
        key = band * n_sec + np.minimum(sector.astype(np.int64), n_sec - 1)
    order = np.argsort(key, kind="stable")
    _, first = np.unique(key[order], return_index=True)
    models, ids, centres, radii, points = [], [], [], [], []
    for a, b in zip(first, [*first[1:], len(order)], strict=True):
        fid = order[a:b]
        used, local = np.unique(f[fid], return_inverse=True)
        pts = v[used]
        model = coal.BVHModelOBBRSS()
        model.beginModel(len(fid), len(used))
        model.addVertices(np.ascontiguousarray(pts))
        model.addTriangles(np.ascontiguousarray(local.reshape(-1, 3), dtype=np.int64))
        model.endModel()
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        models.append(model)
        ids.append(fid)
        centres.append(centre)
        radii.append(float(np.max(np.linalg.norm(pts - centre, axis=1))))
        points.append(pts)
    return MeshCells(tuple(models), tuple(ids), np.array(centres), np.array(radii), tuple(points))


def n_theta(deflection_deg: float) -> int:
    """Angular steps for a deflection bound [deg]: a multiple of 4 (half-turn symmetric)."""
    return 4 * math.ceil(360.0 / deflection_deg / 4 - 1e-9)


def mesh_length(geo: ThreadGeometry) -> float:
    """Length of the bolt that is meshed [m]: ``min(length, height + chamfer + 2P)``.

    Above it the bolt cannot reach the nut unless tilted beyond the search's 30°.
    """
    return min(geo.length, geo.height + geo.chamfer + 2 * geo.pitch)


@lru_cache(maxsize=8)
def bolt_mesh(geo: ThreadGeometry, deflection_deg: float = DEFLECTION_DEG) -> ThreadMesh:
    """The bolt's mesh in the bolt frame (tip disk at ``z = 0``, top at :func:`mesh_length`)."""
    n = n_theta(deflection_deg)
    top = mesh_length(geo)
    verts, faces, lo, hi = _surface(geo, geo.bolt_radius, 0.0, top, n, (0.0, geo.chamfer))
    c0, c1 = len(verts), len(verts) + 1
    verts = np.vstack([verts, [[0.0, 0.0, 0.0], [0.0, 0.0, top]]])
    faces = np.concatenate([faces, _fan(lo, c0), _fan(hi, c1)])
    return _finish(verts, faces, math.radians(360.0 / n), CELL_PITCHES * geo.pitch)


def nut_outer_radius(geo: ThreadGeometry) -> float:
    """Outer radius of the modelled nut [m] (a cylinder; 0.8 d beyond the countersink)."""
    return max(geo.countersink / 2, geo.size.d / 2) + 0.8 * geo.size.d


@lru_cache(maxsize=8)
def nut_mesh(geo: ThreadGeometry, deflection_deg: float = DEFLECTION_DEG) -> ThreadMesh:
    """The nut's mesh in the nut (world) frame: bore, top and bottom annuli, outer wall."""
    n = n_theta(deflection_deg)
    verts, faces, lo, hi = _surface(
        geo, geo.nut_radius, -geo.height, 0.0, n, (geo.countersink_depth, 0.0)
    )
    theta = 2 * math.pi * np.arange(n) / n
    Ro = nut_outer_radius(geo)
    top = np.column_stack([Ro * np.cos(theta), Ro * np.sin(theta), np.zeros(n)])
    bot = top.copy()
    bot[:, 2] = -geo.height
    top_ids = len(verts) + np.arange(n)
    bot_ids = top_ids + n
    verts = np.vstack([verts, top, bot])
    faces = np.concatenate([faces, _band(hi, top_ids), _band(top_ids, bot_ids), _band(bot_ids, lo)])
    return _finish(verts, faces, math.radians(360.0 / n))


def chordal_deviation(mesh: ThreadMesh, gap, samples: int = 20000, seed: int = 0) -> float:
    """Largest ``|gap|`` [m] at facet centres (a sample of ``samples`` facets)."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(mesh.faces), size=min(samples, len(mesh.faces)), replace=False)
    centres = mesh.vertices[mesh.faces[idx]].mean(axis=1)
    return float(np.max(np.abs(gap(centres))))
