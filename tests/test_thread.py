"""The thread family (docs/design.md §33): ISO geometry, meshes against the exact solids,
the contact search's symmetries, the force view and the sweep.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("trimesh")
pytest.importorskip("coal")

from conftest import PROBLEMS, run_slow
from scipy.spatial.transform import Rotation

import forcedist as fd
from forcedist.certificate import dual_vectors, verify_certificate
from forcedist.cones import ConeSpec, in_dual_cone
from forcedist.errors import InputError
from forcedist.layout import Layout
from forcedist.thread import forces as fv
from forcedist.thread.analysis import analyse_start
from forcedist.thread.contact import Pose
from forcedist.thread.edges import crease_curve, edge_offsets, normal_separation, position_tolerance
from forcedist.thread.geometry import HELICAL, ThreadGeometry
from forcedist.thread.iso import (
    ToleranceClass,
    bolt_deviation,
    nut_deviation,
    parse_class,
    parse_size,
    parse_tolerance,
)
from forcedist.thread.mesh import chordal_deviation, mesh_length, nut_outer_radius
from forcedist.thread.refine import refine
from forcedist.thread.states import Start, _com_min_angle, load_lever, load_of
from forcedist.thread.sweep import searcher_for, summarise

MU, MASS, PUSH = 0.3, 0.005, 2.0
GEO = fd.load_problem(PROBLEMS / "thread_m8_three_point.toml").geometry  # M8x1.25 6H/6g


def _random_start(rng: np.random.Generator) -> Start:
    return Start(
        math.radians(rng.uniform(-4, 4)),
        math.radians(rng.uniform(-4, 4)),
        math.radians(rng.uniform(0, 360)),
        tuple(rng.uniform(-3e-4, 3e-4, 2)),
    )


_rng = np.random.default_rng(3)
HELICAL_START = [_random_start(_rng) for _ in range(3)][2]
"""A start whose contacts all lie on helical nut flanks (roll -0.87°, pitch 0.13°, yaw 155°)."""


@pytest.fixture(scope="module")
def rh():
    return searcher_for(GEO, 0.5)


def _euler(R: np.ndarray) -> tuple[float, float, float]:
    r, p, y = Rotation.from_matrix(R).as_euler("XYZ")
    return float(r), float(p), float(y)


def _screwed(start: Start, theta: float) -> Start:
    Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    r, p, y = _euler(Q @ start.rotation())
    o = Q[:2, :2] @ np.asarray(start.offset)
    return Start(r, p, y, (float(o[0]), float(o[1])))


def _screw_map(x: np.ndarray, theta: float, geo: ThreadGeometry) -> np.ndarray:
    Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    return Q @ x + np.array([0.0, 0.0, geo.hand * geo.lead * theta / (2 * math.pi)])


# ----- ISO geometry ----------------------------------------------------------------------
def test_iso_sizes_profile_and_deviations():
    m8 = parse_size("M8")
    assert m8.pitch == pytest.approx(1.25e-3) and parse_size("M12").pitch == pytest.approx(1.75e-3)
    assert parse_size("M6").pitch == pytest.approx(1e-3) and parse_size("M10").pitch == 1.5e-3
    assert parse_size("M8x1").pitch == pytest.approx(1e-3)
    assert m8.d2 == pytest.approx(8e-3 - 0.649519e-3 * 1.25, abs=1e-9)  # ISO 724 value 7.188
    assert m8.d1 == pytest.approx(8e-3 - 1.082532e-3 * 1.25, abs=1e-9)  # 6.647
    assert bolt_deviation("g", 1.25) == pytest.approx(-(15 + 11 * 1.25) * 1e-6)
    assert nut_deviation("H", 1.25) == 0.0 and parse_class("6H/6g") == ("H", "g")
    for bad in ("M9", "M8x2", "8", "M8x1.25x3"):
        with pytest.raises(InputError):
            parse_size(bad)
    with pytest.raises(InputError):
        parse_class("6g/6H")
    # the flanks at 60°: the basic bolt and nut surfaces coincide on the flanks (6H/6h)
    basic = ThreadGeometry(m8)
    th = np.linspace(0, 2 * math.pi, 50)
    z = -1e-3 + 0.1e-3 * np.sin(7 * th)
    rb, rn = basic.bolt_radius(th, z - basic.height), basic.nut_radius(th, z)
    assert np.all(rn[rn < rb - 1e-12] >= 0) and np.all(rb <= rn + 1e-12)


def test_iso_flat_widths_and_right_hand_sense():
    """ISO 68-1 flats: the bolt crest (at ``d/2``) is ``P/8`` wide, the nut crest (at
    ``D1/2``) ``P/4``; the right-hand thread is invariant under a turn by +θ about +z with a
    rise of ``+Pθ/2π`` (tightened clockwise seen from above), the left hand under a fall.
    """
    basic = ThreadGeometry(parse_size("M8"))
    P, s = basic.pitch, basic.size
    u = np.linspace(-P / 2, P / 2, 200001)
    du = u[1] - u[0]
    tri = basic._tri(u)
    assert np.sum(tri >= s.d / 2) * du == pytest.approx(P / 8, abs=2 * du)
    assert np.sum(tri <= s.d1 / 2) * du == pytest.approx(P / 4, abs=2 * du)
    fundamental = s.H
    assert fundamental == pytest.approx(0.8660254 * P)
    assert s.d2 == pytest.approx(s.d - 0.6495191 * P)
    assert s.d1 == pytest.approx(s.d - 1.0825318 * P)
    rng = np.random.default_rng(1)
    r, th = rng.uniform(3.2e-3, 4.3e-3, 500), rng.uniform(-math.pi, math.pi, 500)
    x = np.column_stack([r * np.cos(th), r * np.sin(th), rng.uniform(-4e-3, -2e-3, 500)])
    for hand in (1, -1):
        geo = replace(GEO, hand=hand)
        theta = 0.7
        Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
        up = x @ Q.T + np.array([0.0, 0.0, P * theta / (2 * math.pi)])
        down = x @ Q.T - np.array([0.0, 0.0, P * theta / (2 * math.pi)])
        same, other = (up, down) if hand == 1 else (down, up)
        assert np.allclose(geo.nut_gap(same), geo.nut_gap(x), atol=1e-12)
        assert not np.allclose(geo.nut_gap(other), geo.nut_gap(x), atol=1e-6)


def test_iso_965_positions_grades_and_bad_classes():
    """Every fundamental deviation against ISO 965-1's formulas, the grades parsed from the
    class, and bad classes refused naming ``thread.class`` with the valid options.
    """
    for p_mm in (0.5, 1.0, 1.25, 1.5, 1.75, 2.0):
        for pos, base in (("e", 50.0), ("f", 30.0), ("g", 15.0), ("h", None)):
            want = 0.0 if base is None else -(base + 11 * p_mm) * 1e-6
            assert bolt_deviation(pos, p_mm) == pytest.approx(want, abs=1e-15)
        assert nut_deviation("G", p_mm) == pytest.approx((15 + 11 * p_mm) * 1e-6, abs=1e-15)
        assert nut_deviation("H", p_mm) == 0.0
    assert parse_tolerance("6H/6g") == ToleranceClass(6, "H", 6, "g")
    assert parse_tolerance("6G/6e") == ToleranceClass(6, "G", 6, "e")
    assert parse_tolerance("7H/8g") == ToleranceClass(7, "H", 8, "g")
    assert parse_tolerance(" 4G/5f ").deviations(1.25) == pytest.approx(
        ((15 + 13.75) * 1e-6, -(30 + 13.75) * 1e-6)
    )
    for bad, options in (
        ("9H/6g", ["4", "5", "6", "7", "8"]),
        ("6H/3g", ["4", "5", "6", "7", "8"]),
        ("6K/6g", ["G", "H"]),
        ("6H/6d", ["e", "f", "g", "h"]),
        ("6g/6H", ["G", "H"]),
        ("M8", ["6H/6g", "6G/6e", "7H/8g"]),
    ):
        with pytest.raises(InputError) as err:
            parse_tolerance(bad)
        assert err.value.field == "thread.class" and list(err.value.options) == options, bad
    table = {
        "kind": "thread",
        "mu": 0.2,
        "thread": {"designation": "M8", "class": "7H/8e"},
        "bolt": {"mass": 0.01},
        "start": {},
    }
    p = fd.io.problem_from_table(table, ".")
    assert p.geometry.es == pytest.approx(-(50 + 11 * 1.25) * 1e-6)
    with pytest.raises(InputError) as err:
        fd.io.problem_from_table({**table, "thread": {"designation": "M8", "class": "6H/6x"}}, ".")
    assert err.value.field == "thread.class"


def _coaxial_rest(geo: ThreadGeometry) -> float:
    """Height [m] of the coaxial bolt's tip when it rests on the nut's flank, two leads deep
    (exact surfaces: the flanks are parallel, so any point of the bolt's flank samples the
    least gap).
    """
    z = np.linspace(0.3 * geo.pitch, 2 * geo.lead, 4001)
    pts = np.column_stack([geo.bolt_radius(np.zeros_like(z), z), np.zeros_like(z), z])

    def least(t: float) -> float:
        return float(np.min(geo.nut_gap(pts + np.array([0.0, 0.0, t]))))

    # teeth centred in the grooves at -2L (free, touching for 6H/6h); P/8 lower they overlap
    hi, lo = -2 * geo.lead, -2 * geo.lead - geo.pitch / 8
    assert least(hi) >= -1e-15 and least(lo) < 0
    while hi - lo > 1e-13:
        mid = 0.5 * (lo + hi)
        hi, lo = (hi, mid) if least(mid) < -1e-15 else (mid, lo)
    return hi


def test_larger_clearance_lowers_the_resting_bolt_as_expected():
    """ISO 965-1 clearance at maximum material: the bolt's pitch radius shrinks by ``|es|/2``
    and the nut's grows by ``EI/2``, so on the 60° flanks the coaxial bolt rests lower by
    ``(|es| + EI) / (2√3)`` than the basic (6H/6h) one, for every class.
    """
    size = parse_size("M8")
    basic = _coaxial_rest(ThreadGeometry(size))
    for cls in ("6H/6g", "6H/6f", "6H/6e", "6G/6h", "6G/6e"):
        nut, bolt = parse_class(cls)
        geo = ThreadGeometry.iso(size, nut, bolt)
        drop = (abs(geo.es) + geo.EI) / (2 * math.sqrt(3))
        assert _coaxial_rest(geo) == pytest.approx(basic - drop, abs=1e-10), cls
    assert _coaxial_rest(ThreadGeometry.iso(size, "G", "e")) < _coaxial_rest(GEO)


# ----- meshes against the exact surfaces --------------------------------------------------
def test_meshes_state_their_deflection_and_chordal_deviation(rh):
    assert math.degrees(rh.bolt.deflection) <= 0.5 and math.degrees(rh.nut.deflection) <= 0.5
    meshed = replace(GEO, length=mesh_length(GEO))  # the top disk closes the meshed part
    assert chordal_deviation(rh.bolt, meshed.bolt_gap) < 15e-6  # chamfer creases; else < 0.1 µm
    centres = rh.nut.vertices[rh.nut.faces].mean(axis=1)
    bore = np.hypot(centres[:, 0], centres[:, 1]) < nut_outer_radius(GEO) - 1e-6
    assert float(np.max(np.abs(GEO.nut_gap(centres[bore])))) < 20e-6  # the outer wall is not


def test_mesh_contact_agrees_with_exact_contact(rh):
    """At fixed poses coal's nearest points and the exact contact agree.

    Face contact (the coaxial bolt two leads deep, lowered onto its flank: a line along
    the helix): coal's points lie on the exact surfaces within the flank's chordal
    deviation and the mesh facet's normal is within 1° of the exact normal there.  Edge
    contacts at the entry: by position only (:func:`_edge_contact_against_mesh`).
    """
    hi = -2 * GEO.lead
    assert rh.min_gap(Pose(np.eye(3), np.array([0.0, 0.0, hi])), [])[0] > 0  # in the play
    lo = hi - GEO.pitch / 4
    while hi - lo > 1e-10:
        mid = 0.5 * (lo + hi)
        if rh.min_gap(Pose(np.eye(3), np.array([0.0, 0.0, mid])), [])[0] <= 0:
            lo = mid
        else:
            hi = mid
    pose = Pose(np.eye(3), np.array([0.0, 0.0, hi + 2e-6]))
    d, pb, pn, _, tn = rh.mesh_distance(pose)
    assert 1e-6 < d < 3e-6
    assert abs(float(GEO.nut_gap(pn))) < 2e-7 and abs(float(GEO.bolt_gap(pose.inverse(pb)))) < 2e-7
    c = refine(GEO, pose, pb, rh.nut_normal(tn, pn))
    assert c.kind in ("face", "line") and (c.bolt_feature, c.nut_feature) == (
        "bolt_flank",
        "nut_flank",
    )
    exact = _normal_at(GEO.nut_gap, pn)
    assert math.degrees(math.acos(min(1.0, float(exact @ c.mesh_normal)))) <= 1.0
    assert abs(c.depth + 2e-6 * abs(c.normal[2])) < 1e-7  # the gap is the lift along n
    for roll, yaw, ox in EDGE_STARTS:
        _edge_contact_against_mesh(rh, Start(math.radians(roll), 0.0, math.radians(yaw), (ox, 0.0)))


EDGE_STARTS = (
    (3.0, 0.0, 0.0),
    (2.0, 180.0, 0.0),
    (1.0, 90.0, 0.0),
    (0.0, 0.0, 2e-4),
    (1.0, 180.0, 0.0),
    (0.0, 0.0, 8e-4),
    (5.0, 45.0, 0.0),
    (8.0, 270.0, 0.0),
)
"""Starts (roll [deg], yaw [deg], x offset [m]) whose first contact is an edge at the entry."""


def _local_chord(mesh, gap, x: np.ndarray, radius: float = 5e-4) -> float:
    """Largest ``|gap|`` at the facet centres within ``radius`` of ``x`` [m]."""
    centres = mesh.vertices[mesh.faces].mean(axis=1)
    near = np.linalg.norm(centres - x, axis=1) < radius
    return float(np.max(np.abs(gap(centres[near]))))


def _edge_contact_against_mesh(rh, st: Start) -> None:
    """An edge contact at the entry against coal's nearest points (by position).

    At the first-contact pose the exact contact ``p`` (normal ``n``) is refined; the bolt is
    lifted by ``h = 2ε + 1 µm`` along ``n``, beyond the meshes' summed local deviation ``ε``
    (facet centres within 0.5 mm), so the exact nearest pair is ``(p, p + h n)``.  The exact
    separation at coal's nearest point exceeds its least value by at most ``2ε``.  Each of
    coal's points (the bolt's shifted back by ``h n``) is placed against the exact crease
    (:func:`edge_offsets`): across the crease and along the normal within ``ε``, the
    tessellation tolerance; along it within ``ε`` plus the extent of the exact separation's
    ``2ε`` sublevel set along the crease, the valley in which the meshes cannot tell the
    contact's place (docs/design.md §33).
    """
    first = rh.lower(st.rotation(), np.asarray(st.offset))
    c = refine(GEO, first, rh.min_gap(first, [])[1])
    assert c.kind == "edge"
    meshed = replace(GEO, length=mesh_length(GEO))
    eps = _local_chord(rh.nut, GEO.nut_gap, c.point) + _local_chord(
        rh.bolt, meshed.bolt_gap, first.inverse(c.point)
    )
    h = 2 * eps + 1e-6
    d, pb, pn, _, _ = rh.mesh_distance(Pose(first.R, first.t + h * c.normal))
    assert d > 0
    s0 = normal_separation(GEO, first, c.point, c.normal, c.point)
    rise = normal_separation(GEO, first, c.point, c.normal, pn) - s0
    assert rise <= 2 * eps
    crease = crease_curve(GEO, first, c, 1e-4)
    assert crease is not None
    tangent = crease[-1] - crease[0]
    tangent -= (tangent @ c.normal) * c.normal
    tangent /= np.linalg.norm(tangent)
    # coal's point on the solid whose crease it is, against that crease; the other on its face
    nut_edge = GEO.nut_feature(c.point, 1e-8)[1]
    y_b = pb - h * c.normal  # coal's bolt point, for the bolt not lifted
    y, face_gap = (
        (pn, float(GEO.bolt_gap(first.inverse(y_b)))) if nut_edge else (y_b, float(GEO.nut_gap(pn)))
    )
    offsets = edge_offsets(GEO, first, c, y)
    assert offsets is not None
    along, across, normal = offsets
    tol = position_tolerance(GEO, first, c, math.copysign(1.0, along) * tangent, eps)
    print(
        f"edge {c.bolt_feature}/{c.nut_feature} ({'nut' if nut_edge else 'bolt'}'s crease):"
        f" coal's point along {along * 1e6:.1f} µm (tolerance {tol * 1e6:.0f} µm), across"
        f" {across * 1e6:.2f} µm, normal {normal * 1e6:.2f} µm, other point off its face"
        f" {face_gap * 1e6:.2f} µm; eps {eps * 1e6:.2f} µm"
    )
    assert across <= eps and abs(normal) <= eps and abs(face_gap) <= eps, (st, offsets, eps)
    assert abs(along) <= tol, (st, offsets, tol)


def _normal_at(gap, x: np.ndarray, h: float = 1e-9) -> np.ndarray:
    g = np.array([(float(gap(x + h * e)) - float(gap(x - h * e))) / (2 * h) for e in np.eye(3)])
    return g / np.linalg.norm(g)


def _same_search(a, b) -> None:
    """Two analyses of one start: the same state, pose and contacts, bit for bit."""
    assert a.state == b.state and len(a.contacts) == len(b.contacts)
    assert np.array_equal(a.pose.R, b.pose.R) and np.array_equal(a.pose.t, b.pose.t)
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        assert np.array_equal(ca.point, cb.point) and np.array_equal(ca.normal, cb.normal)
        assert (ca.kind, ca.bolt_feature, ca.nut_feature) == (
            cb.kind,
            cb.bolt_feature,
            cb.nut_feature,
        )
        assert ca.depth == cb.depth


@pytest.fixture(scope="module")
def exact():
    from forcedist.thread.search import Searcher

    return Searcher(GEO, 0.5, driver="exact", pivot="fixed")


@pytest.fixture(scope="module")
def fixed():
    """The ``pivot="fixed"`` search with the mesh driver (the drivers matter only there)."""
    from forcedist.thread.search import Searcher

    return Searcher(GEO, 0.5, driver="mesh", pivot="fixed")


def test_mesh_driven_rotations_agree_with_exact_driven(fixed, exact):
    """The default ``mesh`` driver (coal's conservative advancement on the bolt cells away
    from the pivots, finished on the exact solids) reaches the exact driver's state, pose
    and contacts; where coal's meshes touch, the exact least gap outside the pivot is within
    twice the meshes' chordal bound, and coal's clear angle precedes the exact contact.
    """
    from forcedist.thread.queries import PHI_MAX

    rh = fixed
    assert rh.driver == "mesh" and exact.driver == "exact"
    assert 0 < rh.chord < 40e-6
    p = fd.load_problem(PROBLEMS / "thread_m8_three_point.toml")
    a = analyse_start(exact, p.start, p.mu, p.mass, p.push)
    b = analyse_start(rh, p.start, p.mu, p.mass, p.push)
    assert a.state == "stable_three_point"
    _same_search(a, b)
    # the first rotation, about the first contact
    first = rh.lower(p.start.rotation(), np.asarray(p.start.offset))
    p1 = a.contacts[0].point
    F = load_of(p.mass, p.push)
    tau = np.cross(first.apply(GEO.mass_centre) - p1, F)
    axis = tau / np.linalg.norm(tau)
    clear, touch = rh.mesh_rotation(first, p1, axis, PHI_MAX, [p1])
    hit = exact.rotate_until_contact(first, p1, axis, PHI_MAX, [p1])
    assert clear is not None and touch is not None and hit is not None
    assert clear <= hit[0]
    gap = exact.min_gap(first.rotated(p1, axis, touch), [p1])[0]
    print(f"mesh touch {touch:.5f} rad, exact {hit[0]:.5f} rad, exact gap there {gap:.3g} m")
    assert abs(gap) <= 2 * rh.chord


def test_bolt_cells_partition_the_mesh_and_bound_their_points(rh):
    """The bolt's coal cells hold every facet once, their spheres hold their points, and the
    cells' shared-result distance is the distance of the whole meshes.
    """
    import coal

    cells = rh.bolt.cells
    assert len(cells) > 50 and len(rh.nut.cells) == 1
    ids = np.sort(np.concatenate(cells.faces))
    assert np.array_equal(ids, np.arange(len(rh.bolt.faces)))
    for k in range(len(cells)):
        used = np.unique(rh.bolt.faces[cells.faces[k]])
        assert np.array_equal(cells.points[k], rh.bolt.vertices[used])
        assert np.all(np.linalg.norm(cells.points[k] - cells.centres[k], axis=1) <= cells.radii[k])
    whole = coal.BVHModelOBBRSS()
    whole.beginModel(len(rh.bolt.faces), len(rh.bolt.vertices))
    whole.addVertices(rh.bolt.vertices)
    whole.addTriangles(rh.bolt.faces)
    whole.endModel()
    for st in (
        Start(math.radians(1.0), 0.0, math.radians(180.0)),
        Start(0.0, 0.0, 0.0, (8e-4, 0.0)),
    ):
        first = rh.lower(st.rotation(), np.asarray(st.offset))
        for lift in (0.0, 3e-5, 4e-4):
            pose = Pose(first.R, first.t + np.array([0.0, 0.0, lift]))
            res = coal.DistanceResult()
            d = coal.distance(
                whole,
                coal.Transform3s(pose.R, pose.t),
                rh.nut.cells.models[0],
                coal.Transform3s(),
                coal.DistanceRequest(),
                res,
            )
            assert rh.mesh_distance(pose)[0] == pytest.approx(d, abs=1e-12)


THREAD_FILES = sorted(PROBLEMS.glob("thread_*.toml"))


@pytest.mark.parametrize("path", THREAD_FILES, ids=[f.stem for f in THREAD_FILES])
def test_mesh_and_exact_drivers_agree_on_shipped_files(path):
    """Every shipped thread file (each start of a sweep; one in CI, all when slow): with
    ``pivot="fixed"`` the mesh driver and the exact driver give bit-identical states, poses
    and contacts.
    """
    from forcedist.thread.search import Searcher

    p = fd.load_problem(path)
    mesh = Searcher(p.geometry, p.mesh_deflection_deg, driver="mesh", pivot="fixed")
    exact = Searcher(p.geometry, p.mesh_deflection_deg, driver="exact", pivot="fixed")
    starts = [p.start] if p.start is not None else list(p.sweep.starts())
    if not run_slow():
        starts = starts[:1]
    for st in starts:
        a = analyse_start(exact, st, p.mu, p.mass, p.push, stop=p.stop)
        b = analyse_start(mesh, st, p.mu, p.mass, p.push, stop=p.stop)
        _same_search(a, b)


@pytest.mark.slow
def test_mesh_and_exact_drivers_agree_on_random_starts(fixed, exact):
    """Eight seeded random starts (six from above, two deep): the mesh-driven and the
    exact-driven searches reach the same state, pose and contacts, bit for bit.
    """
    rng = np.random.default_rng(5)
    starts = [_random_start(rng) for _ in range(4)] + [_deep_start(rng, GEO) for _ in range(2)]
    starts += [_random_start(rng) for _ in range(2)]
    for st in starts:
        _same_search(
            analyse_start(exact, st, MU, MASS, PUSH), analyse_start(fixed, st, MU, MASS, PUSH)
        )


# ----- symmetries --------------------------------------------------------------------------
def _same(a, b, theta: float, geo: ThreadGeometry, tol: float = 3e-6) -> bool:
    """Same state and contacts moved by the screw map (of ``theta`` plus any whole turn)."""
    if a.state != b.state or len(a.contacts) != len(b.contacts):
        return False
    return any(
        all(
            np.linalg.norm(_screw_map(ca.point, theta + 2 * math.pi * k, geo) - cb.point) <= tol
            for ca, cb in zip(a.contacts, b.contacts, strict=True)
        )
        for k in (-1, 0, 1)
    )


def _screwed_pose(pose: Pose, theta: float, geo: ThreadGeometry) -> Pose:
    Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    return Pose(Q @ pose.R, _screw_map(pose.t, theta, geo))


def _pose_symmetry(rh, pose: Pose, contacts, theta: float) -> int:
    """At a fixed pose, the exact contacts of the screwed pose are the screwed contacts."""
    checked = 0
    moved = _screwed_pose(pose, theta, GEO)
    for c in contacts:
        image = _screw_map(c.point, theta, GEO)
        if c.nut_feature not in HELICAL or image[2] > -GEO.pitch / 8 + GEO.countersink_depth:
            continue
        c2 = refine(GEO, moved, _screw_map(c.mesh_point, theta, GEO))
        assert np.linalg.norm(c2.point - image) < 1e-7
        Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
        # an edge's normal is a difference quotient across its kink: to 1e-3
        assert np.linalg.norm(c2.normal - Q @ c.normal) < (1e-5 if c.kind == "face" else 1e-3)
        assert abs(c2.depth - c.depth) < 1e-9
        checked += 1
    return checked


def test_screw_symmetry_at_fixed_poses(rh):
    """Deep poses of the bolt (its thread screwed into the nut by ``k L``): every exact
    flank contact moves with the screw map, and the vertex test's least gap is invariant.
    """
    a = analyse_start(rh, HELICAL_START, MU, MASS, PUSH)
    deep = Pose(a.pose.R, a.pose.t - np.array([0.0, 0.0, 2 * GEO.lead]))
    contacts = [refine(GEO, deep, c.point - np.array([0.0, 0.0, 2 * GEO.lead])) for c in a.contacts]
    checked = 0
    for theta in (math.radians(37.5), math.radians(-90.0), math.pi):
        checked += _pose_symmetry(rh, deep, contacts, theta)
    assert checked >= 3


def _deep_start(rng: np.random.Generator, geo: ThreadGeometry, tilt_deg: float = 0.12) -> Start:
    """A start lowered from inside the thread: the tip's centre one to two leads deep, its
    teeth centred in the nut's grooves, tilted by up to ``tilt_deg`` about the axis point
    level with the bottom of the countersink (so the bolt stays clear of the entry).
    """
    yaw = rng.uniform(0, 2 * math.pi)
    roll, pitch = np.radians(rng.uniform(-tilt_deg, tilt_deg, 2))
    depth = 2 * geo.lead - geo.hand * geo.lead * yaw / (2 * math.pi)
    zp = geo.countersink_depth - geo.pitch / 8
    R = Start(roll, pitch, yaw).rotation()
    t = np.array([*rng.uniform(-2e-6, 2e-6, 2), zp]) - R @ np.array([0, 0, depth + zp])
    return Start(float(roll), float(pitch), float(yaw), (float(t[0]), float(t[1])), float(-t[2]))


def _screwed_deep(start: Start, theta: float, geo: ThreadGeometry) -> Start:
    """The start moved by the screw map: turned by ``theta`` and raised by ``k L θ / 2π``."""
    s = _screwed(start, theta)
    assert start.depth is not None
    return replace(s, depth=start.depth - geo.hand * geo.lead * theta / (2 * math.pi))


def _check_screw(rh, st: Start, theta: float, pair: tuple | None = None) -> str:
    """Whole starts under the screw map: ``"entry"`` (not checked: a contact of either lies
    off the helical thread), ``"same"`` (same state, final pose and contacts carried by the
    map) or ``"diverged"`` (same state, another final pose: a near-tie between candidate
    contacts in the play, decided by the last bits of a refinement; or the pose and
    contacts carried by the map but the force verdict a tie, :data:`LEVER_TIE`).
    """
    a, b = pair or (
        analyse_start(rh, st, MU, MASS, PUSH),
        analyse_start(rh, _screwed_deep(st, theta, rh.geo), MU, MASS, PUSH),
    )
    if not (a.helical and b.helical):
        return "entry"
    assert a.state == b.state and len(a.contacts) == len(b.contacts), (st, theta)
    Q = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    geo = rh.geo
    # the final poses are screw images of each other (to 1e-5 rad: a pivot on an edge along
    # a flank in the play is refined on a valley flat to 1e-12 m over tens of µm)
    if not (
        np.allclose(b.pose.R, Q @ a.pose.R, atol=1e-5)
        and np.allclose(b.pose.t, _screw_map(a.pose.t, theta, geo), atol=1e-6)
    ):
        return "diverged"
    for ca in a.contacts:  # as sets: near-simultaneous contacts may be found in either order
        image = _screw_map(ca.point, theta, geo)
        cb = min(b.contacts, key=lambda c: float(np.linalg.norm(c.point - image)))
        # such a point may slide along its valley, but the image still touches both solids;
        # in a near-line valley (flat along the helix, docs/design.md §33) the geometry does
        # not fix its place, so the image need only lie in the same valley
        near = np.linalg.norm(image - cb.point) < (1e-6 if ca.kind == "face" else geo.pitch / 8)
        assert near or (ca.kind != "face" and len(rh.merged(b.pose, [cb.point, image])) == 1), (
            st,
            theta,
        )
        assert abs(float(geo.nut_gap(image))) < 2e-7, (st, theta)
        assert abs(float(geo.bolt_gap(b.pose.inverse(image)))) < 2e-7, (st, theta)
        assert ca.kind == cb.kind
        if ca.kind == "face":  # at a kink (an edge) the piece's name is either neighbour's
            assert (ca.bolt_feature, ca.nut_feature) == (cb.bolt_feature, cb.nut_feature)
        # an edge's normal is a difference quotient across its kink: looser (matched only by
        # its valley, a contact's place and so its normal are not fixed: not compared); a
        # non-face contact matched within P/8 along its valley has its normal turned with the
        # thread by the angle between its image and its match (the helix's own symmetry)
        if near:
            n_a = Q @ ca.normal
            if ca.kind != "face":
                dth = math.atan2(cb.point[1], cb.point[0]) - math.atan2(image[1], image[0])
                n_a = Rotation.from_rotvec([0, 0, dth]).as_matrix() @ n_a
            assert np.linalg.norm(n_a - cb.normal) < (1e-4 if ca.kind == "face" else 1e-2)
    assert a.force is not None and b.force is not None
    if a.force.held != b.force.held:  # only a three-contact verdict that is a tie
        assert len(a.contacts) == 3, (st, theta)  # (every pair of three is an edge)
        assert min(_edge_lever(a, geo), _edge_lever(b, geo)) < LEVER_TIE, (st, theta)
        return "diverged"
    return "same"


LEVER_TIE = 1e-4
"""A three-contact force verdict is a tie when the load's line passes an edge of the support
(two of its contacts) within this fraction of the edge's length: the pose's uncertainty of a
near-tie in the play (nanometres to a micrometre) can put it on either side.  Measured: a
half-turn pair (seed 16) at three contacts, a crest edge and a 0.65 µm line across the
bolt, with edge levers 2.5e-6 and 3.6e-6, held at 0.20 rad in one run and not in the other."""


def _edge_lever(a, geo: ThreadGeometry) -> float:
    """The least ``|load_lever|`` about an edge (two contacts) of ``a``'s support."""
    com, F = a.pose.apply(geo.mass_centre), load_of(MASS, PUSH)
    out = math.inf
    for i, ci in enumerate(a.contacts):
        for ck in a.contacts[i + 1 :]:
            d = float(np.linalg.norm(ck.point - ci.point))
            u = (ck.point - ci.point) / d
            out = min(out, abs(load_lever(com, ci.point, u, F, d)))
    return out


def test_screw_symmetry_on_a_whole_segment_start(half):
    """CI sample of the 50-pair test: a bolt-segment start (:func:`_inner_start`, seed 6)
    screwed by -37.5° reaches the same state with the screwed contacts; every contact of
    both runs lies on the helical thread clear of the nut's ends (``"entry"`` otherwise).
    """
    st = _inner_start(np.random.default_rng(6), HALF_GEO)
    turned = _screwed_deep(st, -math.pi, HALF_GEO)  # the half-turn relation's (-t, ψ+π, -o)
    assert turned.roll == pytest.approx(-st.roll) and turned.pitch == pytest.approx(-st.pitch)
    assert np.allclose(turned.offset, -np.asarray(st.offset), atol=1e-12)
    assert _check_screw_inner(half, st, math.radians(-37.5)) == "same"


def _check_screw_inner(s, st: Start, theta: float) -> str:
    """:func:`_check_screw` of a bolt-segment start, ``"entry"`` also when a contact of either
    run lies within ``P/8`` of the nut's ends (the run-out or the countersink: not helical).
    """
    geo = s.geo
    pair = (
        analyse_start(s, st, MU, MASS, PUSH),
        analyse_start(s, _screwed_deep(st, theta, geo), MU, MASS, PUSH),
    )
    lo, hi = -geo.height + geo.pitch / 8, geo.countersink_depth - geo.pitch / 8
    if not all(lo < c.point[2] < hi for a in pair for c in a.contacts):
        return "entry"
    return _check_screw(s, st, theta, pair)


SCREW_TIES = 3
"""Flank-only screw pairs of the 50 that may end at another pose of the same state (a
near-tie, see :func:`test_screw_symmetry_on_50_random_starts`); measured 3 with the
rolling default and its moment stop (2 under the earlier centre-of-mass stop, 0 with
``pivot="fixed"``)."""


@pytest.mark.slow
def test_screw_symmetry_on_50_random_starts(half):
    """Screw symmetry on 50 flank-only pairs: random starts of the 2 mm bolt segment 3 to 4
    leads deep (:func:`_inner_start`), each against its screw image by a random angle in
    ``[-180°, 180°)`` that is a multiple of the 0.5° mesh step (the image is the same pair
    of meshes, turned).  Starts are drawn until 50 pairs have every contact, in both runs,
    on the helical thread clear of the nut's ends; the others (run-out or countersink) are
    counted separately and not checked.  Every checked pair reaches the same state, with
    the same force verdict (asserted in :func:`_check_screw`).  The final pose and contacts
    are the screw image on all but at most ``SCREW_TIES`` pairs: a pair may end at another
    pose of the same state when two candidate contacts tie within the bisection tolerance
    (a crest edge lying along a flank in the play, whose gap is flat along the helix to
    ~1e-12 m over tens of µm), so the last bits of the refinement pick the pivot
    (docs/design.md §33).  Measured (seed 17) with the rolling default, its moment stop
    and the jump rules: 48 same, 2 diverged (each the same state), 5 starts touching the
    nut's ends (not checked), about 10 min on two shared cores (before the jump rules 47
    same and 3 diverged; under the earlier centre-of-mass stop 48 same and 2 diverged; with
    ``pivot="fixed"``: 50 same, 0 diverged, 97 s); the allowance of 3 is that tie.
    """
    rng = np.random.default_rng(17)
    count = {"same": 0, "diverged": 0, "entry": 0}
    while count["same"] + count["diverged"] < 50:
        st = _inner_start(rng, HALF_GEO)
        theta = math.radians(0.5 * int(rng.integers(-360, 360)))
        try:
            count[_check_screw_inner(half, st, theta)] += 1
        except InputError:  # the tilted bolt overlaps the nut at its starting depth
            continue
    print(f"screw symmetry on 50 flank-only pairs: {count}")
    assert count["diverged"] <= SCREW_TIES


def test_mirror_relation_right_to_left_hand(rh):
    lh = searcher_for(GEO.mirrored(), 0.5)
    t, psi, o = math.radians(2.0), math.radians(180.0), (1e-4, 2e-4)
    a = analyse_start(rh, Start(t, 0.0, psi, o), MU, MASS, PUSH)
    b = analyse_start(lh, Start(-t, 0.0, -psi, (o[0], -o[1])), MU, MASS, PUSH)
    assert a.state == b.state and len(a.contacts) == len(b.contacts)
    M = np.diag([1.0, -1.0, 1.0])
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        assert np.linalg.norm(M @ ca.point - cb.point) < 1e-6
        assert ca.kind == cb.kind
        # an edge's normal is a difference quotient across the kink: looser
        assert np.linalg.norm(M @ ca.normal - cb.normal) < (1e-4 if ca.kind == "face" else 1e-2)
        if ca.kind == "face":  # at a kink the piece's name is either neighbour's
            assert ca.nut_feature == cb.nut_feature
    assert (a.force.held, a.force.margin is None) == (b.force.held, b.force.margin is None)


def test_half_turn_is_the_screw_image(rh):
    """(-t, ψ + π, -o) is (t, ψ, o) turned by π: at the deep poses, the screw map of a half
    turn carries one's flank contacts onto the other's; the starts' states agree.
    """
    s = HELICAL_START
    o = np.asarray(s.offset)
    # Rz(π) Rx(r) Ry(p) Rz(ψ) = Rx(-r) Ry(-p) Rz(ψ + π): the tilt changes sign
    turned = Start(-s.roll, -s.pitch, s.yaw + math.pi, tuple(-o))
    assert np.allclose(
        Rotation.from_rotvec([0, 0, math.pi]).as_matrix() @ s.rotation(), turned.rotation()
    )
    a = analyse_start(rh, s, MU, MASS, PUSH)
    deep = Pose(a.pose.R, a.pose.t - np.array([0.0, 0.0, 2 * GEO.lead]))
    contacts = [refine(GEO, deep, c.point - np.array([0.0, 0.0, 2 * GEO.lead])) for c in a.contacts]
    assert _pose_symmetry(rh, deep, contacts, math.pi) >= 1


HALF_GEO = replace(GEO, length=2.0e-3, countersink=0.0)
"""A 2 mm bolt segment in the nut without a countersink: started 3 to 4 leads deep, it stays
more than ``L/2 + P/8`` from the nut's ends, so the screw map of a half turn carries the
whole search onto itself."""


def _inner_start(rng: np.random.Generator, geo: ThreadGeometry, tilt_deg: float = 0.15) -> Start:
    """A start of the bolt segment 3 to 4 leads deep, teeth centred in the grooves, tilted
    by up to ``tilt_deg`` about its mid-length point on the axis.
    """
    yaw = rng.uniform(0, 2 * math.pi)
    roll, pitch = np.radians(rng.uniform(-tilt_deg, tilt_deg, 2))
    depth = 4 * geo.lead - geo.hand * geo.lead * yaw / (2 * math.pi)
    zp = -depth + geo.length / 2
    R = Start(roll, pitch, yaw).rotation()
    t = np.array([*rng.uniform(-2e-6, 2e-6, 2), zp]) - R @ np.array([0, 0, depth + zp])
    return Start(float(roll), float(pitch), float(yaw), (float(t[0]), float(t[1])), float(-t[2]))


def _check_half_turn(s, st: Start) -> str:
    """The relation on a whole start: the right-hand start at ``(-t, ψ + π, -o)`` (raised by
    ``L/2``) is the screw image of ``(t, ψ, o)`` under a half turn (:func:`_check_screw`).

    ``"entry"`` when a contact of either lies within ``L/2 + P/8`` of the nut's ends (where
    the half-turn image of the nut is not the nut).
    """
    geo = s.geo
    turned = Start(-st.roll, -st.pitch, st.yaw + math.pi, (-st.offset[0], -st.offset[1]), st.depth)
    turned = replace(turned, depth=st.depth - geo.lead / 2)
    image = _screwed_deep(st, math.pi, geo)
    assert np.allclose(turned.rotation(), image.rotation(), atol=1e-12)
    assert np.allclose(turned.offset, image.offset, atol=1e-15)
    assert turned.depth == pytest.approx(image.depth, abs=1e-15)
    lo = -geo.height + geo.pitch / 8 + geo.lead / 2
    hi = geo.countersink_depth - geo.pitch / 8 - geo.lead / 2
    pair = tuple(analyse_start(s, x, MU, MASS, PUSH) for x in (st, turned))
    if not all(lo < c.point[2] < hi for a in pair for c in a.contacts):
        return "entry"
    return _check_screw(s, st, math.pi, pair)


@pytest.fixture(scope="module")
def half():
    return searcher_for(HALF_GEO, 0.5)


def test_half_turn_on_a_whole_start(half):
    """CI sample of the half-turn relation on a whole start (the slow test: 30 starts)."""
    assert _check_half_turn(half, _inner_start(np.random.default_rng(21), HALF_GEO)) == "same"


@pytest.mark.slow
def test_half_turn_on_30_random_starts(half):
    """30 seeded random starts of the bolt segment (every contact on a helical flank, clear of
    the nut's ends): the half-turn start reaches the same state, and at least 27 of 30 the
    screw image of the pose and contacts (the others a near-tie in the play: at most 3).
    Measured with the rolling default (seed 16): 29 same, 1 diverged (the force verdict a
    tie, :data:`LEVER_TIE`), 0 entry, 346 s on two shared cores (before the jump rules of
    docs/design.md §33 were widened: 30 same).
    """
    rng = np.random.default_rng(16)
    count = {"same": 0, "diverged": 0, "entry": 0}
    while sum(count.values()) < 30:
        st = _inner_start(rng, HALF_GEO)
        try:
            count[_check_half_turn(half, st)] += 1
        except InputError:  # the tilted bolt overlaps the nut at its starting depth
            continue
    print(f"half turn on 30 starts: {count}")
    assert count["entry"] == 0 and count["same"] >= 27 and count["diverged"] <= 3


# ----- force view ------------------------------------------------------------------------
def test_stable_three_point_state_passes_with_positive_margin():
    sol = fd.solve(fd.load_problem(PROBLEMS / "thread_m8_three_point.toml"))
    assert sol.result.state == "stable_three_point"
    assert sol.status == "optimal" and sol.margin_level is not None and sol.margin_level > 0
    a = sol.result.analysis
    assert a.force.check.passed
    F = load_of(MASS, PUSH)
    assert np.allclose(sol.forces.sum(axis=0), -F, atol=1e-6)
    data = sol.to_dict()
    assert {"headline", "contacts", "state", "margin"} <= set(data)
    assert data["headline"].startswith("stable three-point")


def test_unstable_two_point_pivot_twist_is_a_certificate(rh):
    a = analyse_start(rh, Start(math.radians(3.0), 0.0, 0.0), MU, MASS, PUSH)
    stage = next(s for s in a.history if s.state == "unstable_two_point")
    c1, c2 = stage.contacts
    F = load_of(MASS, PUSH)
    load = np.concatenate([F, np.cross(stage.com - c1.point, F)])
    st = fv.stance([c1.point, c2.point], [c1.normal, c2.normal], MU, load, c1.point)
    layout = Layout(st)
    axis = (c2.point - c1.point) / np.linalg.norm(c2.point - c1.point)
    moment = float(axis @ load[3:])
    assert abs(moment) > 0
    cert = fv.pivot_certificate(layout, c1.point, axis, moment)
    assert cert is not None and cert.verified and verify_certificate(layout, cert)
    for g in dual_vectors(layout, cert):  # G_iᵀ y in every dual cone
        assert in_dual_cone(g, MU, None, ConeSpec(), 1e-9 * np.linalg.norm(cert.y))
    assert float(cert.y @ load) > 0
    # about this stage's fixed axis, which passes below the centre of mass, z_c is least only
    # after turning about 180° minus the tilt; a quasi-stable stop of the rolling search comes
    # from its rolled path, whose axis moves with the pivots (docs/design.md §33)
    assert _com_min_angle(stage.com, c1.point, axis) > math.pi / 2
    view = fv.two_point_view(st, MU)
    assert not view.held and view.axis_moment == pytest.approx(
        abs(moment) * np.sign(view.axis_moment)
    )


# ----- files, sweep --------------------------------------------------------------------------
def test_file_round_trip_and_bad_input():
    p = fd.load_problem(PROBLEMS / "thread_m8_offset.toml")
    again = fd.io.problem_from_table(
        p.to_table() if hasattr(p, "to_table") else fd.families.of(p).dump(p), "."
    )
    assert again.geometry == p.geometry and again.start == p.start
    base = {
        "kind": "thread",
        "mu": 0.2,
        "thread": {"designation": "M8"},
        "bolt": {"mass": 0.01},
        "start": {},
    }
    for change, field in (
        ({"thread": {"designation": "M9"}}, "thread.designation"),
        ({"start": {"roll_deg": 45.0}}, "start.roll_deg"),
        ({"mu": -1.0}, "mu"),
        ({"bolt": {"mass": 0.01, "wheels": 3}}, "bolt.wheels"),
    ):
        with pytest.raises(InputError) as err:
            fd.io.problem_from_table({**base, **change}, ".")
        assert err.value.field.endswith(field), (err.value.field, field)


def test_first_contact_of_the_offset_start_is_on_the_chamfer():
    sol = fd.solve(fd.load_problem(PROBLEMS / "thread_m8_offset.toml"))
    first = sol.result.analysis.history[0].contacts[0]
    assert first.bolt_feature == "bolt_chamfer"


SWEEP_CURVE = """M8x1.25 6H/6g from above (roll r, yaw 0° and 180°, mu 0.3, 5 g, push 2 N),
rolling pivots with the moment stop, measured per tilt (yaw 0° | yaw 180°):

- 1°, 6°, 12°: stable three-point, held (margins 0.256, 0.257, 0.269 rad; the chamfer edge
  along the crease of the countersink and a flank, a short line) | stable three-point,
  held (0.142, 0.143, 0.147 rad);
- 18°: held (0.272) | three contacts the cones cannot hold;
- 25°, 28°: held (0.268, 0.264) | held (0.264, 0.257);
- 30° (the schema's largest tilt): stable three-point, not held | the same.

So every start up to 28° but one (18° at yaw 180°) reaches a good state
(:func:`~forcedist.thread.sweep.is_good`), and at 30° the bolt lies on the countersink
and the chamfer edges, three contacts whose cones cannot hold the load."""


@pytest.mark.slow
def test_sweep_map_and_stable_fraction_ends(rh):
    """The stable-fraction curve's two ends, 1° against 30° of roll at yaw 0° and 180°
    (the measured curve: :data:`SWEEP_CURVE`): at 1° both starts reach a held three-point
    state (yaw 0° on a point and the two ends of a short line), at 30° neither (three
    contacts the cones cannot hold), so the stable fraction falls from 1 to 1/2.
    """
    starts = [
        Start(math.radians(r), 0.0, math.radians(y)) for r in (1.0, 30.0) for y in (0.0, 180.0)
    ]
    res = summarise([analyse_start(rh, s, MU, MASS, PUSH) for s in starts])
    assert sum(res.fractions.values()) == pytest.approx(1.0)
    assert len(res.tilts) == 2 and res.stable_fraction.shape == (2,)
    states = [(a.state, a.force.held, a.restoring) for a in res.starts]
    assert [s[:2] for s in states[:2]] == [("stable_three_point", True)] * 2
    assert [c.kind for c in res.starts[0].contacts].count("line") == 2
    assert [s[:2] for s in states[2:]] == [("stable_three_point", False)] * 2
    assert res.stable_fraction.tolist() == [1.0, 0.5]
    assert math.degrees(res.good_tilt) == pytest.approx(1.0)
    assert all(abs(c.depth) <= 1e-6 * GEO.pitch for a in res.starts for c in a.contacts)


def test_sweep_ends_through_an_executor():
    """CI sample of the sweep's two ends (1° against 30° of roll, yaw 180°; the slow test
    adds yaw 0°), through an executor with the progress bar: the small tilt reaches a held
    three-point state, the large one three contacts that the cones cannot hold.
    """
    from concurrent.futures import ThreadPoolExecutor

    from forcedist.thread.sweep import run_sweep

    starts = [Start(math.radians(r), 0.0, math.pi) for r in (1.0, 30.0)]
    with ThreadPoolExecutor(1) as ex:
        res = run_sweep(GEO, starts, MU, MASS, PUSH, executor=ex, progress=True)
    assert [a.start for a in res.starts] == starts
    assert res.starts[0].state == "stable_three_point" and res.starts[0].force.held
    assert res.starts[1].state == "stable_three_point" and not res.starts[1].force.held
    assert res.stable_fraction.tolist() == [1.0, 0.5]


def test_culled_candidates_give_the_full_least_gap(rh):
    """The per-window culling (Lipschitz bound) never hides a contact: over a rotation
    window the least gap of the candidates equals the full least gap wherever that is below
    the culling threshold, and a culled point stays clear.
    """
    first = rh.lower(Start(math.radians(3.0), 0.0, 0.0).rotation(), np.zeros(2))
    p1 = rh.min_gap(first, [])[1]
    axis = np.array([0.0, 1.0, 0.0])
    reach = float(np.max(np.linalg.norm(first.apply(rh.bolt.vertices) - p1, axis=1)))
    window = GEO.pitch / 4 / reach
    rho_b, rho_n = rh._radii(first, p1, axis)
    sub = rh.candidates(first, rho_b * window, rho_n * window)
    assert 0 < len(sub[0]) < len(rh._bolt_points) / 2
    for phi in np.linspace(0.0, window, 7):
        pose = first.rotated(p1, axis, phi)
        full, culled = rh.min_gap(pose, [p1]), rh.min_gap(pose, [p1], sub)
        assert culled[0] >= full[0] - 1e-15
        if full[0] <= 0.0:
            assert culled[0] == pytest.approx(full[0], abs=1e-15)


def test_rolling_pivots_on_the_three_point_file():
    """``Searcher(pivot="roll")`` (the default): the pivots roll to the lowest points of
    their valleys, so the three-point file reaches the same state with every contact's depth
    below 1e-8 m and no test point of either solid overlapping the other beyond that; the
    new contacts are distinct minima (a gap maximum of at least ``DISTINCT`` on the path
    between every pair).
    """
    from forcedist.thread.search import Searcher
    from forcedist.thread.valleys import DISTINCT

    roll = Searcher(GEO, 0.5, pivot="roll")
    p = fd.load_problem(PROBLEMS / "thread_m8_three_point.toml")
    a = analyse_start(roll, p.start, p.mu, p.mass, p.push)
    assert a.state == "stable_three_point" and len(a.contacts) == 3
    assert all(abs(c.depth) < 1e-8 for c in a.contacts)
    assert roll.min_gap(a.pose, [])[0] > -1e-8
    params = roll.bolt_params(a.pose, np.array([c.point for c in a.contacts]))
    for i in range(3):
        for j in range(i + 1, 3):
            assert roll.barrier(a.pose, params[i : i + 1], params[j])[0] >= DISTINCT
    with pytest.raises(InputError):
        Searcher(GEO, 0.5, pivot="slide")


@pytest.fixture(scope="module")
def rolling():
    from forcedist.thread.search import Searcher

    return Searcher(GEO, 0.5, pivot="roll")


def test_valley_rule_keeps_a_line_contact_one_and_tells_turns_apart(rh):
    """The distinct-contact rule of the rolling search (docs/design.md §33): at the coaxial
    rest the flanks touch along the helix, so two touching points a radian apart on it lie
    in one valley (no gap rise of ``DISTINCT`` between them); the same flank one turn up
    is another valley (the crest between them rises by far more than ``DISTINCT``).
    """
    from forcedist.thread.valleys import DISTINCT

    # one lead deeper than the rest computed there (a lead along z maps the thread to itself)
    pose = Pose(np.eye(3), np.array([0.0, 0.0, _coaxial_rest(GEO) - GEO.lead]))
    z = np.linspace(0.3 * GEO.pitch, 2 * GEO.lead, 4001)
    z0 = float(z[np.argmin(rh.surface_gap(pose, np.zeros_like(z), z))])
    a = np.array([[0.0, z0]])
    along = np.array([1.0, z0 + GEO.hand * GEO.lead / (2 * math.pi)])
    up = np.array([0.0, z0 + GEO.pitch])
    for q in (a[0], along, up):
        assert abs(float(rh.surface_gap(pose, q[0], q[1]))) < 1e-9  # all three touch
    assert rh.barrier(pose, a, along)[0] < DISTINCT
    assert rh.barrier(pose, a, up)[0] > 100 * DISTINCT


def _two_point(rolling):
    p = fd.load_problem(PROBLEMS / "thread_m8_two_point.toml")
    assert p.geometry == GEO
    return p


def test_rolling_search_refuses_instead_of_reporting_a_deep_state(rolling, monkeypatch):
    """A start whose contacts are deeper than ``DEPTH_TOL · P`` (here: a tolerance made
    negative, since the rolled contacts close to 1e-16 m) or whose pivots cannot be kept in
    contact within the correction cap is ``search_failed`` with its reason, in the result,
    the headline and the Solution.
    """
    from forcedist.thread import rolled
    from forcedist.thread import rolling as roll_module
    from forcedist.thread.answer import solution_of

    p = _two_point(rolling)
    ok = analyse_start(rolling, p.start, p.mu, p.mass, p.push, stop=p.stop)
    assert ok.state == "unstable_two_point" and ok.failure == ""
    assert max(c.depth for c in ok.contacts) <= roll_module.DEPTH_TOL * GEO.pitch
    monkeypatch.setattr(rolled, "DEPTH_TOL", -1e-6)
    deep = analyse_start(rolling, p.start, p.mu, p.mass, p.push, stop=p.stop)
    assert deep.state == "search_failed" and "refused" in deep.failure
    sol = solution_of(deep, p.mu, 0.0)
    assert sol.status == "solver_error" and sol.message == deep.failure
    assert sol.result.headline.startswith("search failed")
    assert sol.result.to_dict()["failure"] == deep.failure
    monkeypatch.setattr(rolled, "DEPTH_TOL", roll_module.DEPTH_TOL)
    monkeypatch.setattr(roll_module, "ROLL_CAP", 1e-12)
    capped = analyse_start(rolling, p.start, p.mu, p.mass, p.push, stop=p.stop)
    assert capped.state == "search_failed" and capped.failure.startswith("step 2")


def test_rolling_search_on_the_offset_file_does_not_diverge(rolling):
    """The offset start's chamfer contact splits and rolls round the countersink into the
    bore; with the twist correction every step stays closed (the translation-only
    correction reached 0.47 mm): a three-point state with every depth and every test
    point's overlap within ``DEPTH_TOL · P``.
    """
    from forcedist.thread.rolling import DEPTH_TOL

    p = fd.load_problem(PROBLEMS / "thread_m8_offset.toml")
    assert p.geometry == GEO
    a = analyse_start(rolling, p.start, p.mu, p.mass, p.push)
    tol = DEPTH_TOL * GEO.pitch
    assert a.state == "stable_three_point", a.failure
    assert all(abs(c.depth) <= tol for c in a.contacts)
    assert rolling.min_gap(a.pose, [])[0] >= -tol


def _distinct_or_refused(searcher, a) -> None:
    """A rolling search's answer: refused with its reason, or distinct shallow contacts."""
    from forcedist.thread.rolling import DEPTH_TOL

    if a.state == "search_failed":
        assert a.failure and a.force is None
        return
    tol = DEPTH_TOL * searcher.geo.pitch
    points = [c.point for c in a.contacts]
    # a line contact is its valley's two ends, listed together: they share one valley
    kinds = [c.kind for c in a.contacts]
    assert kinds.count("line") % 2 == 0
    lines = kinds.count("line") // 2
    assert len(searcher.merged(a.pose, points)) >= len(points) - lines, a.start
    assert all(c.depth <= tol for c in a.contacts) and searcher.min_gap(a.pose, [])[0] >= -tol
    from forcedist.thread.rolling import JUMP

    for i, p in enumerate(points):
        for j, q in enumerate(points[i + 1 :], i + 1):
            # the two ends of one line (listed together) are distinct places of one valley
            ends = (
                kinds[i] == kinds[j] == "line" and j == i + 1 and kinds[:i].count("line") % 2 == 0
            )
            assert np.linalg.norm(p - q) > (JUMP * searcher.geo.pitch if ends else 1e-6)


def test_merged_pivots_are_one_contact(rh):
    """``Searcher.merged``: points in one valley (coincident, or a radian apart along the
    coaxial flanks' line contact) are one contact; the same flank one turn up is another.
    """
    pose = Pose(np.eye(3), np.array([0.0, 0.0, _coaxial_rest(GEO) - GEO.lead]))
    z = np.linspace(0.3 * GEO.pitch, 2 * GEO.lead, 4001)
    z0 = float(z[np.argmin(rh.surface_gap(pose, np.zeros_like(z), z))])
    a = pose.apply(GEO.bolt_point(0.0, z0))
    along = pose.apply(GEO.bolt_point(1.0, z0 + GEO.hand * GEO.lead / (2 * math.pi)))
    up = pose.apply(GEO.bolt_point(0.0, z0 + GEO.pitch))
    assert len(rh.merged(pose, [a, a + 1e-10])) == 1
    assert len(rh.merged(pose, [a, along])) == 1
    kept = rh.merged(pose, [a, up, along])
    assert len(kept) == 2 and kept[0] is a and kept[1] is up


def test_valley_extent_tells_line_contacts_from_point_contacts(rh):
    """``Searcher.valley_extent``: on the coaxial flanks (a line contact) the valley runs the
    whole half turn each way within ``DISTINCT``; the tilted three-point file's chamfer
    contact is a point (its valley far shorter than ``LINE_VALLEY · P``).
    """
    from forcedist.thread.valleys import LINE_STEP, LINE_VALLEY

    pose = Pose(np.eye(3), np.array([0.0, 0.0, _coaxial_rest(GEO) - GEO.lead]))
    z = np.linspace(GEO.lead, 2 * GEO.lead, 4001)  # a half lead clear of the tip
    z0 = float(z[np.argmin(rh.surface_gap(pose, np.zeros_like(z), z))])
    a, b, length = rh.valley_extent(pose, pose.apply(GEO.bolt_point(0.0, z0)))
    r = float(GEO.bolt_radius(np.asarray(0.0), np.asarray(z0)))
    arc = 2 * math.pi * math.hypot(r, GEO.lead / (2 * math.pi))  # a whole turn of helix
    assert length == pytest.approx(arc, abs=2 * LINE_STEP * GEO.pitch)
    assert b[2] - a[2] == pytest.approx(GEO.lead, rel=1e-2)  # the ends a turn apart
    p = fd.load_problem(PROBLEMS / "thread_m8_three_point.toml")
    first = analyse_start(rh, p.start, p.mu, p.mass, p.push, stop="one_point")
    c = first.contacts[0]
    assert rh.valley_extent(first.pose, c.point)[2] < LINE_VALLEY * GEO.pitch / 4


def test_three_contacts_tip_over_the_edge_the_load_lies_beyond():
    """``_tipping_edges`` on a flat triangle under a downward load (normals up, into the
    bolt): a centre of mass above the triangle tips over no edge; one beyond an edge tips
    over that edge only, with the load's moment about it.
    """
    from forcedist.thread.contact import ThreadContact
    from forcedist.thread.rolled import _tipping_edges

    up = np.array([0.0, 0.0, 1.0])
    pts = [np.array(v, dtype=float) for v in ([0, 0, 0], [1, 0, 0], [0, 1, 0])]
    cs = [ThreadContact(x, up, "face", "b", "n", 0.0, x, up) for x in pts]
    F = np.array([0.0, 0.0, -2.0])
    assert _tipping_edges(cs, np.array([0.2, 0.2, 1.0]), F) == []
    tips = _tipping_edges(cs, np.array([0.8, 0.8, 1.0]), F)  # beyond the edge (1, 2)
    assert [e for _, e in tips] == [(1, 2)]
    # moment about the edge from (1,0,0) to (0,1,0): |F| times the distance 0.6/√2 beyond it
    assert tips[0][0] == pytest.approx(2.0 * 0.6 / math.sqrt(2))
    assert [e for _, e in _tipping_edges(cs, np.array([-0.3, 0.2, 1.0]), F)] == [(0, 2)]


def test_rolling_search_merges_pivots_on_a_deep_start(rolling, monkeypatch):
    """``_deep_start(rng(6))``: step 3 stops where the load's moment about the rolled axis
    changes sign, here by a jump of a pivot to another low point of its valley, so the
    state is three-point on the other pivot and the jump's two ends, held by the cones,
    with distinct contacts within ``DEPTH_TOL · P``.  Without that rule (the turn's
    ``moment_of`` dropped) the two rolled pivots fall into one valley (before the merge
    rule both reached z = -0.65 mm with depths equal to 1e-13 and the start was reported
    three-point on two identical contacts): the merged pivot is one contact, step 2 runs
    again about it, and the state found has distinct contacts within ``DEPTH_TOL · P``.
    """
    from forcedist.thread.search import Searcher

    st = _deep_start(np.random.default_rng(6), GEO)
    a = analyse_start(rolling, st, MU, MASS, PUSH)
    assert a.state == "stable_three_point", a.failure
    assert [c.kind for c in a.contacts].count("line") == 2
    assert a.force.held and a.force.margin > 0.0 and a.agree
    _distinct_or_refused(rolling, a)
    turn = Searcher.roll_until_contact
    monkeypatch.setattr(
        Searcher,
        "roll_until_contact",
        lambda self, pose, pivots, axis_of, limit, stop_of=None, leaving=None, extra=0, **kw: turn(
            self, pose, pivots, axis_of, limit, stop_of, leaving, extra
        ),
    )
    a = analyse_start(rolling, st, MU, MASS, PUSH)
    assert a.merges >= 1
    states = [h.state for h in a.history]
    assert "one_point" in states[states.index("unstable_two_point") :]  # back to step 2
    assert a.state == "stable_three_point", a.failure
    _distinct_or_refused(rolling, a)


def test_contacts_in_one_valley_are_refused(rolling):
    """The final check: a state listing one contact twice is ``search_failed``, never a
    three-point state on two identical contacts.
    """
    from forcedist.thread import rolled

    p = _two_point(rolling)
    ok = analyse_start(rolling, p.start, p.mu, p.mass, p.push, stop=p.stop)
    c1, c2 = ok.contacts
    F = load_of(p.mass, p.push)
    bad = rolled._checked_finish(
        rolling, p.start, "stable_three_point", [c1, c1, c2], ok.pose, [], [], F, p.mu
    )
    assert bad.state == "search_failed" and "distinct" in bad.failure


@pytest.mark.slow
def test_rolling_search_on_seeded_deep_starts(rolling):
    """Deep starts (seeds 0-15, those clear of the nut at their depth): every answer has
    distinct contacts within ``DEPTH_TOL · P`` or is refused.  Measured with the moment
    stop: 9 clear starts, all stable three-point, none refused (under the earlier stop at
    the centre of mass's lowest point on the rolled path: 3 three-point and 6 quasi-stable
    two-point whose axis moments did not vanish; with neither rule all 9 were three-point,
    4 after merges).
    """
    states = []
    for seed in range(16):
        try:
            st = _deep_start(np.random.default_rng(seed), GEO)
            a = analyse_start(rolling, st, MU, MASS, PUSH)
        except InputError:  # the tilted bolt overlaps the nut at its starting depth
            continue
        states.append(a.state)
        _distinct_or_refused(rolling, a)
    print(f"seeded deep starts: {states}")
    assert len(states) == 9 and "search_failed" not in states


def test_the_top_end_rim_is_an_edge():
    """The bolt's top end meets its thread in a rim, a kink of the bolt surface: a contact
    there is an ``edge`` (the segment of the half-turn tests touches the nut flanks with it);
    the end face's inside is not.
    """
    th = 0.3
    r = float(HALF_GEO.bolt_radius(np.asarray(th), np.asarray(HALF_GEO.length)))
    rim = np.array([r * math.cos(th), r * math.sin(th), HALF_GEO.length])
    assert HALF_GEO.bolt_feature(rim, 1e-8) == ("bolt_top", True)
    assert HALF_GEO.bolt_feature(np.array([0.0, 0.0, HALF_GEO.length]), 1e-8) == ("bolt_top", False)


def test_rolling_step_3_keeps_the_centre_of_mass_descending(rolling):
    """Step 3 ends where the load's moment about the rolled contact axis vanishes (the
    rolled pivots move the axis, so the lowest point about one axis is not that of the
    path), or at a third contact.  The M8 start at 1° roll once rolled 30° over the
    countersink rim with its centre of mass rising by 0.9 mm and its tip 0.8 mm above the
    nut, and was reported as toppling (``unstable_two_point``); now the centre of mass ends
    no higher than at the two-point stage and the tip stays in the entry.
    """
    from forcedist.thread.queries import PHI_MAX

    a = analyse_start(rolling, Start(math.radians(1.0), 0.0, 0.0), MU, MASS, PUSH)
    assert a.state != "search_failed", a.failure
    two = [h for h in a.history if h.state == "unstable_two_point"][-1]
    assert a.pose is not None and a.pose.t[2] < 0.0
    assert a.history[-1].com[2] <= two.com[2] + 1e-9
    assert a.history[-1].angle < PHI_MAX / 10
    _distinct_or_refused(rolling, a)


@pytest.mark.slow
def test_rolling_search_re_reads_a_stalled_flat_valley():
    """A half-turn segment start (the 20th of the slow test's seed) whose step-3 close
    stalled 89 nm deep and was refused: a move's minima, searched again at the base pose,
    lay lower than the base's (its pattern search had stopped above the bottom of a flat
    flank valley), so no move could look better.  The close now restarts from the base with
    the lower minima and the start is answered (three-point or quasi-stable two-point)
    with every contact within ``DEPTH_TOL · P``.
    """
    from forcedist.thread.search import Searcher

    s = Searcher(HALF_GEO, 0.5, pivot="roll")
    st = Start(
        0.001380876974403042,
        0.0002763315474124677,
        5.428140998059956,
        (1.0188040756901338e-06, 1.8201062698119365e-06),
        0.003920104668858747,
    )
    a = analyse_start(s, st, MU, MASS, PUSH)
    assert a.state in ("stable_three_point", "quasi_stable_two_point"), a.failure
    _distinct_or_refused(s, a)
