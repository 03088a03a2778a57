"""Contact wrench cones (docs/design.md §36): membership against the feasibility solve,
Caron, Pham & Nakamura's closed form for a rectangle, limits and transforms.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import forcedist as fd
from forcedist.distribution.planner import cwc as cwc_mod
from forcedist.distribution.planner.cwc import WrenchCone, wrench_cone

pytest.importorskip("cdd")

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def _feasible(problem: fd.DistributionProblem, w: np.ndarray) -> fd.Solution:
    return fd.Distributor(problem, objective="feasible").solve(wrench=w)


def _face_points(c: WrenchCone) -> list[tuple[np.ndarray, np.ndarray]]:
    """A point in the relative interior of each face, with the face's unit normal."""
    out = []
    for a, b in zip(c.face, c.face_offset, strict=True):
        on_rays = c.span[np.abs(c.span @ a) <= 1e-9]
        if c.bounded:
            on_v = c.vertices[np.abs(c.vertices @ a - b) <= 1e-9 * max(1.0, abs(b))]
            if not len(on_v):
                continue
            p = on_v.mean(axis=0) + (on_rays.sum(axis=0) if len(on_rays) else 0.0)
        else:
            if not len(on_rays):
                continue
            p = on_rays.mean(axis=0)
        out.append((p, a))
    return out


def _check_membership(problem: fd.DistributionProblem, c: WrenchCone, rng, n_inside=6) -> dict:
    """Inside (generator combinations), outside (pushed along face normals), thin band."""
    counts = {"inside": 0, "outside": 0, "band_in": 0, "band_out": 0}
    scale = float(np.linalg.norm(problem.wrench)) or 100.0
    for _ in range(n_inside):
        w = rng.exponential(size=len(c.span)) @ c.span if len(c.span) else np.zeros(6)
        if c.bounded:
            lam = rng.exponential(size=len(c.vertices))
            w = w + lam @ c.vertices / lam.sum()
        w = w * (scale / max(np.linalg.norm(w), 1e-12)) if not c.bounded else w
        assert c.contains(w)
        sol = _feasible(problem, w)
        assert sol.status == "optimal", (sol.status, sol.message)
        counts["inside"] += 1
    pts = _face_points(c)
    rng.shuffle(pts)
    for p, a in pts[:8]:
        size = max(float(np.linalg.norm(p)), 1.0) if c.bounded else scale / np.linalg.norm(p)
        base = p * (1.0 if c.bounded else size)
        unit = max(float(np.linalg.norm(base)), 1e-9)
        for key, step in (("outside", 0.05), ("band_out", 2e-5), ("band_in", -2e-5)):
            w = base + step * unit * a
            sol = _feasible(problem, w)
            if step > 0:
                assert not c.contains(w, tol=1e-12)
                assert sol.status == "infeasible", (key, sol.status, sol.message)
                assert sol.certificate is not None
            else:
                # inside a face near its relative interior (faces lie in the cone's subspace)
                if not c.contains(w):
                    continue
                sol = _feasible(problem, w)
                assert sol.status == "optimal", (key, sol.status, sol.message)
            counts[key] += 1
    for e in c.face_equalities:  # off the cone's subspace: infeasible with a certificate
        w = (
            c.span.mean(axis=0) if len(c.span) else c.vertices.mean(axis=0)
        ) * scale + 1e-4 * scale * e
        sol = _feasible(problem, w)
        assert sol.status == "infeasible" and sol.certificate is not None
        counts["outside"] += 1
    return counts


SHIPPED = [
    "humanoid_double_support.toml",
    "quadruped_flat.toml",
    "box_on_wedge.toml",
    "hexapod_tripod_slope.toml",
    "infeasible_stance.toml",
]


@pytest.mark.parametrize("name", SHIPPED)
def test_membership_on_shipped_problems(name: str) -> None:
    problem = fd.load_problem(PROBLEMS / name).with_cone(fd.ConeSpec("pyramid", 4, "inner"))
    c = wrench_cone(problem)
    assert c.exact
    counts = _check_membership(problem, c, np.random.default_rng(1))
    assert counts["inside"] > 0 and counts["outside"] > 0
    assert counts["band_out"] > 0 and counts["band_in"] > 0  # both sides of the boundary
    # the problem's own load: the cone says what the feasibility solve says
    assert c.contains(problem.wrench) == (_feasible(problem, problem.wrench).status == "optimal")


def test_membership_of_a_bounded_grasp() -> None:
    """The three-finger grasp with fn_max (fn_min dropped to keep the polytope small)."""
    p = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    p = p.replace(contacts=tuple(dataclasses.replace(c, fn_min=0.0) for c in p.contacts))
    p = p.with_cone(fd.ConeSpec("pyramid", 3, "inner"))
    c = wrench_cone(p)
    assert c.bounded and c.exact and np.all(c.face_offset > 0)
    counts = _check_membership(p, c, np.random.default_rng(2), n_inside=4)
    assert counts["band_out"] > 0


@pytest.mark.parametrize(("loads", "lengths"), [(1e-3, 1e-3), (1e6, 1.0), (1e6, 1e3), (1.0, 1e-3)])
def test_bounded_grasp_at_load_and_length_scales(loads: float, lengths: float) -> None:
    """The bounded grasp's polytope scales with the problem (§36).

    Before its vertices reached cdd in units of the bounds, loads x 1e6 raised cdd's own
    ``RuntimeError`` ("numerical inconsistency"); with a floor on the length scale, lengths
    x 1e-3 gave another face count.  Vertices are the unit problem's, scaled.
    """
    import strategies as strat

    base = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    base = base.replace(contacts=tuple(dataclasses.replace(c, fn_min=0.0) for c in base.contacts))
    base = base.with_cone(fd.ConeSpec("pyramid", 3, "inner"))
    p = strat.scale_problem(base, loads, lengths)
    c, ref = wrench_cone(p), wrench_cone(base)
    assert c.bounded and np.isfinite(c.face).all() and np.isfinite(c.face_offset).all()
    assert len(c.face) == len(ref.face)
    assert c.length == pytest.approx(ref.length * lengths, rel=1e-12)
    # vertices: the unit problem's with forces x loads, moments x loads x lengths
    s = np.r_[np.full(3, loads), np.full(3, loads * lengths)]
    assert len(c.vertices) == len(ref.vertices)
    got = c.vertices / s
    for v_ref in ref.vertices:
        assert np.min(np.linalg.norm(got - v_ref, axis=1)) <= 1e-7 * np.linalg.norm(v_ref)
    # membership agrees with the feasibility solve (its load scale is the problem's)
    counts = _check_membership(p, c, np.random.default_rng(7), n_inside=3)
    assert counts["inside"] == 3 and counts["outside"] > 0


def test_cdd_faces_that_miss_a_generator_are_refused(monkeypatch) -> None:
    """cdd's floating point losing a face is a SolverError naming ``contacts``, not an answer."""
    real = cwc_mod._check_faces

    def shifted(arr, V, ineq, lin):
        arr = arr.copy()
        arr[ineq[:1], 0] -= 1.0  # one face moved inward past the generators
        real(arr, V, ineq, lin)

    monkeypatch.setattr(cwc_mod, "_check_faces", shifted)
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    with pytest.raises(fd.SolverError, match=r"^contacts: .*miss a generator"):
        wrench_cone(p)


def _random_stance(rng, n: int, k: int) -> fd.DistributionProblem:
    contacts = []
    for i in range(n):
        tilt = rng.uniform(0, 0.6)
        az = rng.uniform(0, 2 * math.pi)
        normal = [math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)]
        pos = rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.2]
        contacts.append(
            fd.PointContact(name=f"c{i}", position=pos, normal=normal, mu=rng.uniform(0.3, 1.0))
        )
    body = fd.Body(mass=10.0, com=[0.0, 0.0, 0.5])
    return fd.DistributionProblem(
        contacts=tuple(contacts), body=body, cone=fd.ConeSpec("pyramid", k, "inner")
    )


@pytest.mark.parametrize("seed", range(4))
def test_membership_on_random_stances(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = [2, 3, 3, 4][seed]
    problem = _random_stance(rng, n, int(rng.integers(3, 6)))
    c = wrench_cone(problem)
    if n == 2:
        assert c.dimension == 5 and len(c.face_equalities) == 1  # the moment about the axis
    counts = _check_membership(problem, c, rng, n_inside=4)
    assert counts["inside"] == 4 and counts["outside"] > 0
    assert counts["band_out"] > 0 and counts["band_in"] > 0


# ----- Caron, Pham & Nakamura (2015) -------------------------------------------------------
def _caron_rows(X: float, Y: float, mu: float) -> np.ndarray:
    """The 16 rows ``U w_c <= 0`` of the contact wrench at the rectangle's centre."""
    rows = [
        [1, 0, -mu, 0, 0, 0],
        [-1, 0, -mu, 0, 0, 0],
        [0, 1, -mu, 0, 0, 0],
        [0, -1, -mu, 0, 0, 0],
        [0, 0, -Y, 1, 0, 0],
        [0, 0, -Y, -1, 0, 0],
        [0, 0, -X, 0, 1, 0],
        [0, 0, -X, 0, -1, 0],
    ]
    s = (X + Y) * mu
    for sy in (-1, 1):
        for sx in (-1, 1):
            rows.append([sy * Y, sx * X, -s, -sy * mu, -sx * mu, -1])
            rows.append([sy * Y, sx * X, -s, sy * mu, sx * mu, 1])
    U = np.array(rows, dtype=float)
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def _rows_match(A: np.ndarray, B: np.ndarray, tol: float) -> float:
    """Largest distance of each row of ``A`` to its nearest row of ``B`` (and back)."""
    d = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
    return max(float(d.min(axis=1).max()), float(d.min(axis=0).max()))


@pytest.mark.parametrize(("X", "Y", "mu"), [(0.11, 0.05, 0.7), (0.2, 0.08, 0.4), (0.05, 0.05, 1.0)])
def test_caron_closed_form(X: float, Y: float, mu: float) -> None:
    centre = np.array([0.3, -0.2, 0.1])
    verts = centre + np.array([[X, Y, 0], [-X, Y, 0], [-X, -Y, 0], [X, -Y, 0]])
    foot = fd.SurfaceContact(
        name="foot", vertices=verts, normal=[0, 0, 1], mu=mu, tangent=[1.0, 1.0, 0.0]
    )
    # outer 4-facet pyramid with t1 on the diagonal: edges (±mu, ±mu, 1) in the edge frame
    problem = fd.DistributionProblem(
        contacts=(foot,),
        body=fd.Body(mass=1.0, com=[0, 0, 1], point=[0.0, 0.0, 0.0]),
        cone=fd.ConeSpec("pyramid", 4, "outer"),
    )
    c = wrench_cone(problem).at(centre)
    assert c.exact and len(c.face) == 16 and len(c.face_equalities) == 0
    # the applied wrench w = -w_c: A w <= 0  <=>  (-A) w_c <= 0
    assert _rows_match(-c.face, _caron_rows(X, Y, mu), 1e-12) < 1e-12


def test_default_tangent_frame_gives_another_correct_cone() -> None:
    X, Y, mu = 0.11, 0.05, 0.7
    verts = np.array([[X, Y, 0], [-X, Y, 0], [-X, -Y, 0], [X, -Y, 0]])
    foot = fd.SurfaceContact(name="foot", vertices=verts, normal=[0, 0, 1], mu=mu)
    problem = fd.DistributionProblem(
        contacts=(foot,), body=fd.Body(mass=1.0, com=[0, 0, 1]), cone=fd.ConeSpec("pyramid", 4)
    )
    c = wrench_cone(problem)
    assert len(c.face) > 16
    assert _rows_match(-c.face, _caron_rows(X, Y, mu), 1e-12) > 1e-3
    counts = _check_membership(problem, c, np.random.default_rng(5), n_inside=3)
    assert counts["band_out"] > 0


# ----- approximations, transforms, limits, JSON ----------------------------------------
def test_inner_outer_of_exact_cones_and_their_gap() -> None:
    problem = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    inner = wrench_cone(problem, facets=8, approximation="inner")
    outer = wrench_cone(problem, facets=8, approximation="outer")
    assert not inner.exact and inner.gap is not None and inner.gap > 0
    assert inner.gap == pytest.approx(outer.gap, abs=1e-12)
    assert all(outer.contains(g) for g in inner.span)  # inner ⊂ outer
    coarse = wrench_cone(problem, facets=4)
    assert coarse.gap is not None and coarse.gap > inner.gap  # more facets, smaller gap


def test_reference_point_transform_keeps_membership() -> None:
    problem = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml").with_cone("pyramid")
    c = wrench_cone(problem)
    new = np.array([0.4, -1.0, 2.0])
    moved = c.at(new)
    rng = np.random.default_rng(0)
    for _ in range(20):
        w = rng.normal(size=6) * [100, 100, 100, 10, 10, 10]
        w_new = fd.wrench.shift_wrench(w, problem.reference_point, new)
        assert c.contains(w) == moved.contains(w_new)
    back = moved.at(problem.reference_point)
    assert _rows_match(back.face, c.face, 1e-9) < 1e-9


def test_bounded_contact_limit_is_refused_clearly() -> None:
    contacts = tuple(
        fd.PointContact(name=f"c{i}", position=[i, 0, 0], normal=[0, 0, 1], mu=0.5, fn_max=10.0)
        for i in range(cwc_mod.MAX_BOUNDED_CONTACTS + 1)
    )
    p = fd.DistributionProblem(contacts=contacts, body=fd.Body(mass=1.0, com=[0, 0, 1]))
    with pytest.raises(fd.LimitExceededError, match="at most 3 bounded contacts"):
        wrench_cone(p)


def _homogeneous_rows(rng, n: int) -> fd.LinearForceConstraint:
    """Three random rows coupling two contacts each: ``(F_i - F_j)·u <= 0``,
    ``(F_i - a F_j)·e_z >= 0`` (``a`` in [0.5, 2]) and ``(F_i - F_j)·v = 0``.

    Equal forces satisfy all three, so the cone keeps its dimension.
    """
    C = np.zeros((3, 3 * n))
    for r in range(3):
        i, j = rng.choice(n, 2, replace=False)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        a = 1.0
        if r == 1:
            d, a = np.array([0.0, 0.0, 1.0]), rng.uniform(0.5, 2.0)
        C[r, 3 * i : 3 * i + 3] = d
        C[r, 3 * j : 3 * j + 3] = -a * d
    return fd.LinearForceConstraint(
        C, np.array([-np.inf, 0.0, 0.0]), np.array([0.0, np.inf, 0.0]), ("le", "ge", "eq")
    )


@pytest.mark.parametrize("seed", range(3))
def test_membership_with_homogeneous_linear_constraints(seed: int) -> None:
    """``C F <= 0``, ``>= 0``, ``= 0`` rows keep a cone: projected by cdd, checked against
    the feasibility solve (which sees the rows) inside, outside and in the thin band.
    """
    rng = np.random.default_rng(300 + seed)
    p = _random_stance(rng, int(rng.integers(3, 5)), 4)
    q = p.replace(constraints=(_homogeneous_rows(rng, len(p.contacts)),))
    c = wrench_cone(q)
    free = wrench_cone(p)
    assert c.exact and not c.bounded and np.all(c.face_offset == 0)
    assert c.constraint_rows == 3 and c.headline.endswith("3 linear constraint rows)")
    d = json.loads(json.dumps(c.to_dict()))
    assert d["constraint_rows"] == 3 and c.at([0.1, 0.2, 0.3]).constraint_rows == 3
    counts = _check_membership(q, c, rng)
    assert counts["inside"] > 0 and counts["outside"] > 0
    assert counts["band_out"] > 0 and counts["band_in"] > 0
    # a sub-cone of the unconstrained one, and a proper one: the rows cut
    assert all(free.contains(g) for g in c.span)
    assert not all(c.contains(g) for g in free.span)


def test_membership_with_a_homogeneous_constraint_on_surface_feet() -> None:
    """The humanoid's feet (eight corner atoms, 24 variables) with ``F_L,z >= F_R,z``: the
    left foot carries at least as much as the right one.
    """
    p = fd.load_problem(PROBLEMS / "humanoid_double_support.toml")
    p = p.with_cone(fd.ConeSpec("pyramid", 4, "inner"))
    n = len(p.contacts)
    C = np.zeros((1, 3 * n))
    C[0, 2], C[0, 5] = 1.0, -1.0
    q = p.replace(constraints=(fd.LinearForceConstraint(C, [0.0], [np.inf]),))
    c = wrench_cone(q)
    counts = _check_membership(q, c, np.random.default_rng(7))
    assert counts["band_out"] > 0 and counts["band_in"] > 0
    # the vertical load alone: feasible at the feet's middle, not under the right foot only
    right = np.asarray(p.contacts[1].position, dtype=float)
    w = np.r_[0, 0, -500.0, np.cross(right - p.reference_point, [0, 0, -500.0])]
    assert not c.contains(w) and _feasible(q, w).status == "infeasible"
    assert wrench_cone(p).contains(w) and _feasible(p, w).status == "optimal"


def test_exact_cones_with_homogeneous_constraints_give_inner_and_outer() -> None:
    rng = np.random.default_rng(5)
    p = _random_stance(rng, 3, 4).with_cone("exact")
    q = p.replace(constraints=(_homogeneous_rows(rng, 3),))
    c = wrench_cone(q)
    assert not c.exact and c.gap is not None and c.gap > 0 and c.counterpart is not None
    assert all(c.counterpart.contains(g) for g in c.span)  # inner inside outer


def test_constraints_that_leave_only_the_zero_wrench() -> None:
    """Rows that no loaded distribution meets: the cone is the origin (6 equalities)."""
    p = _random_stance(np.random.default_rng(2), 3, 4)
    C = np.zeros((3, 9))
    for i in range(3):
        C[i, 3 * i + 2] = 1.0  # every normal (vertical-ish) force component <= 0
    q = p.replace(constraints=(fd.LinearForceConstraint(C, [-np.inf] * 3, [0.0] * 3),))
    c = wrench_cone(q)
    assert c.dimension == 0 and len(c.span) == 0 and len(c.face) == 0
    assert c.contains(np.zeros(6))
    for w in np.random.default_rng(3).normal(size=(3, 6)) * 50:
        assert not c.contains(w) and _feasible(q, w).status == "infeasible"


def test_non_homogeneous_linear_constraints_are_refused() -> None:
    p = _random_stance(np.random.default_rng(0), 3, 4)
    con = fd.LinearForceConstraint(np.ones((1, 9)), np.array([-1.0]), np.array([1e3]))
    with pytest.raises(fd.InputError, match=r"constraints\[0\]\.lower.*non-zero bound"):
        wrench_cone(p.replace(constraints=(con,)))
    half = fd.LinearForceConstraint(np.ones((1, 9)), np.array([-np.inf]), np.array([5.0]))
    with pytest.raises(fd.InputError, match=r"constraints\[0\]\.upper"):
        wrench_cone(p.replace(constraints=(half,)))
    zero = fd.LinearForceConstraint(np.ones((1, 9)), np.array([-np.inf]), np.array([0.0]))
    bounded = p.replace(
        constraints=(zero,),
        contacts=(dataclasses.replace(p.contacts[0], fn_max=10.0), *p.contacts[1:]),
    )
    with pytest.raises(fd.InputError, match="normal-force bounds"):
        wrench_cone(bounded)


def test_too_many_constrained_variables_are_refused() -> None:
    n = cwc_mod.MAX_PROJECTED_VARIABLES // 3 + 1
    p = _random_stance(np.random.default_rng(1), n, 4)
    con = fd.LinearForceConstraint(np.ones((1, 3 * n)), [-np.inf], [0.0])
    with pytest.raises(fd.LimitExceededError, match="at most 36 force variables"):
        wrench_cone(p.replace(constraints=(con,)))


def test_json_keys() -> None:
    p = fd.load_problem(PROBLEMS / "box_on_wedge.toml")
    d = wrench_cone(p).to_dict()
    json.dumps(d)
    assert np.array(d["face"]).shape[1] == 6
    assert np.array(d["face_equalities"]).shape == (1, 6)
    assert np.array(d["span"]).shape[1] == 6
    assert len(d["reference_point"]) == 3 and d["headline"].startswith("5-D")


def test_cli_cone(capsys) -> None:
    from forcedist.cli import main

    assert main(["cone", str(PROBLEMS / "box_on_wedge.toml"), "--json", "--facets", "6"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["facets"] == 6 and len(d["face_equalities"]) == 1
    assert main(["cone", str(PROBLEMS / "quadruped_flat.toml")]) == 0
    assert "contact wrench cone" in capsys.readouterr().out
    assert d["constraint_rows"] == 0
    assert main(["cone", str(PROBLEMS / "fixture_321.toml")]) == 2
    assert "distribution" in capsys.readouterr().err


@pytest.mark.slow
def test_membership_of_the_shipped_grasp_with_fn_min() -> None:
    """The three-finger grasp as shipped (fn_min > 0 too): 784 vertices, ~60 s."""
    p = fd.load_problem(PROBLEMS / "three_finger_grasp.toml").with_cone("pyramid")
    c = wrench_cone(p)
    assert c.bounded and c.exact
    counts = _check_membership(p, c, np.random.default_rng(3), n_inside=4)
    assert counts["band_out"] > 0


@pytest.mark.parametrize(
    "name",
    ["robot_hexapod_tripod_slope.toml", "robot_quadruped_uneven.toml", "robot_torque_bound.toml"],
)
def test_robot_stances_with_effort_limits_are_refused(name: str) -> None:
    """Effort limits ``-tau_max <= Jᵀ F <= tau_max`` have non-zero bounds: a polyhedron."""
    pytest.importorskip("pinocchio")
    p = fd.load_problem(PROBLEMS / name)
    assert p.constraints
    with pytest.raises(fd.InputError, match="non-zero bound"):
        wrench_cone(p)


def test_cli_cone_refuses_effort_limits_in_one_line(capsys) -> None:
    pytest.importorskip("pinocchio")
    from forcedist.cli import main

    assert main(["cone", str(PROBLEMS / "robot_torque_bound.toml"), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "constraints[0].lower" in err, err


def test_caron_closed_form_on_a_turned_and_tilted_rectangle() -> None:
    """The frame transform too: a rectangle yawed 30° and tilted 0.3 rad, off the origin.

    Its faces about the centre, in world coordinates, are taken to the rectangle's edge
    frame ``(R^T f, R^T τ)`` and compared, as ``−w``, with the 16 rows of the closed form.
    """
    X, Y, mu = 0.11, 0.05, 0.6
    cy, sy, ct, st = math.cos(0.5236), math.sin(0.5236), math.cos(0.3), math.sin(0.3)
    R = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, ct, -st], [0, st, ct]]
    )
    centre = np.array([0.4, 0.25, 0.15])
    local = np.array([[X, Y, 0], [-X, Y, 0], [-X, -Y, 0], [X, -Y, 0]])
    foot = fd.SurfaceContact(
        name="foot",
        vertices=centre + local @ R.T,
        normal=R[:, 2],
        mu=mu,
        tangent=R @ [1.0, 1.0, 0.0],
    )
    problem = fd.DistributionProblem(
        contacts=(foot,),
        body=fd.Body(mass=1.0, com=[0, 0, 1], point=[0.0, 0.0, 0.0]),
        cone=fd.ConeSpec("pyramid", 4, "outer"),
    )
    c = wrench_cone(problem).at(centre)
    B_inv = np.zeros((6, 6))  # w_world = blockdiag(R, R) w_local
    B_inv[:3, :3] = B_inv[3:, 3:] = R
    local_rows = c.face @ B_inv
    local_rows /= np.linalg.norm(local_rows, axis=1, keepdims=True)
    assert len(c.face) == 16 and len(c.face_equalities) == 0
    assert _rows_match(-local_rows, _caron_rows(X, Y, mu), 1e-12) < 1e-12


def test_inner_and_outer_bracket_the_exact_cone_by_sampling() -> None:
    """inner ⊆ exact ⊆ outer: wrenches the inner CWC holds are feasible with exact cones,
    and wrenches feasible with exact cones are in the outer CWC; samples on segments from an
    edge of the outer CWC towards the inner one's centre, which cross the gap between them.
    """
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    assert p.cone.type == "exact"
    inner = wrench_cone(p, facets=4, approximation="inner")
    outer = inner.counterpart
    assert outer is not None and outer.approximation == "outer"
    rng = np.random.default_rng(9)
    weight = float(np.linalg.norm(p.wrench))
    seen = {"inner": 0, "exact only": 0, "outer only": 0, "outside": 0}
    centre = inner.span.mean(axis=0)
    centre /= np.linalg.norm(centre)
    for _ in range(40):
        edge = outer.span[rng.integers(len(outer.span))]  # an edge of the outer CWC
        t = rng.uniform(0.0, 0.5)
        w = weight * ((1 - t) * edge + t * centre)
        exact = _feasible(p, w)
        assert exact.status in ("optimal", "infeasible"), exact.status
        if inner.contains(w):
            assert exact.status == "optimal"
            seen["inner"] += 1
        if exact.status == "optimal":
            assert outer.contains(w, tol=1e-7)
            seen["exact only"] += not inner.contains(w)
        else:
            assert exact.certificate is not None
            seen["outer only" if outer.contains(w) else "outside"] += 1
    assert seen["inner"] > 0 and seen["exact only"] > 0 and seen["outer only"] > 0, seen


def test_redundant_rows_and_generators_are_removed() -> None:
    """Every face row and every generator is irredundant, by an LP per row (scipy HiGHS).

    The humanoid's two coplanar soles: their inner corners lie on the edges of the hull of
    all corners, so half of the 32 corner generators are redundant and must be gone.
    """
    from scipy.optimize import linprog

    p = fd.load_problem(PROBLEMS / "humanoid_double_support.toml").with_cone("pyramid")
    c = wrench_cone(p)
    raw = np.vstack([e for e, _ in cwc_mod.contact_generators(p, fd.ConeSpec("pyramid", 4))])
    assert len(raw) == 32 and len(c.span) == 16
    eq = {"A_eq": c.face_equalities, "b_eq": np.zeros(len(c.face_equalities))}
    if not len(c.face_equalities):
        eq = {}
    for i, a in enumerate(c.face):  # max a·w over the other rows, in a box: > 0 iff needed
        others = np.delete(c.face, i, axis=0)
        res = linprog(-a, A_ub=others, b_ub=np.zeros(len(others)), bounds=[(-1, 1)] * 6, **eq)
        assert res.status == 0 and -res.fun > 1e-6, i
    for i, g in enumerate(c.span):  # g = Σ λ_j g_j (j ≠ i), λ >= 0: infeasible iff extreme
        others = np.delete(c.span, i, axis=0)
        res = linprog(np.zeros(len(others)), A_eq=others.T, b_eq=g, bounds=[(0, None)])
        assert res.status == 2, i


def test_cli_cone_bad_options_and_limits(capsys, tmp_path) -> None:
    """Exit 2 and one line naming what is wrong: the flag, the file's field, the limit."""
    from forcedist.cli import main

    quad = str(PROBLEMS / "quadruped_flat.toml")
    assert main(["cone", quad, "--facets", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--facets: must be an integer >= 3" in err
    bounded = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    bounded = bounded.replace(
        contacts=tuple(dataclasses.replace(c, fn_max=200.0) for c in bounded.contacts)
    )
    path = tmp_path / "bounded.toml"
    path.write_text(bounded.to_toml())
    assert main(["cone", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "contacts: " in err and "at most 3 bounded contacts" in err
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace("mu = 0.6", "mu = -0.6", 1))
    assert main(["cone", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "contacts[0].mu" in err


def _face_rays(c: WrenchCone) -> np.ndarray | None:
    """The extreme rays of the faces' own set ``{w: A w <= 0, E w = 0}`` (cdd, unit rows),
    or ``None`` where cdd's floating point cannot enumerate them.
    """
    cdd = pytest.importorskip("cdd")
    rows = [np.r_[0.0, -a] for a in c.face] + [np.r_[0.0, e] for e in c.face_equalities]
    mat = cdd.matrix_from_array(np.array(rows).tolist(), rep_type=cdd.RepType.INEQUALITY)
    mat.lin_set = frozenset(range(len(c.face), len(rows)))
    try:
        gens = cdd.copy_generators(cdd.polyhedron_from_matrix(mat))
    except RuntimeError:
        return None
    g = np.array(gens.array, dtype=float).reshape(-1, 7)
    out = [g[i, 1:] for i in range(len(g)) if g[i, 0] == 0.0]
    out += [s * g[i, 1:] for i in sorted(gens.lin_set) for s in (1.0, -1.0)]
    R = np.array([r for r in out if np.linalg.norm(r) > 0])
    return R / np.linalg.norm(R, axis=1)[:, None]


@pytest.mark.parametrize("seed", [3, 7, 11, 13, 17, 47, 129])
def test_every_extreme_ray_of_the_faces_is_a_realizable_wrench(seed: int) -> None:
    """The faces are not too loose: each extreme ray of their set balances (an independent
    feasibility solve).  Seed 3 is a stance where cdd's redundancy removal dropped six
    faces that were not redundant, leaving a ray 1 % outside the wrench cone; 47 and 129
    are two more such stances (12 of 400 seeds; 7, 11, 13, 17 pass without the repair).
    """
    rng = np.random.default_rng(100 + seed)
    n = [2, 3, 3, 4][seed % 4]
    problem = _random_stance(rng, n, int(rng.integers(3, 6)))
    c = wrench_cone(problem)
    rays = _face_rays(c)
    if rays is None:
        pytest.skip("cdd cannot enumerate this face set's rays in floating point")
    scale = float(np.linalg.norm(problem.wrench)) or 100.0
    for r in rays:
        sol = _feasible(problem, r * scale)
        assert sol.status == "optimal", (r, sol.status, sol.message)


def test_a_face_dropped_by_the_redundancy_removal_is_put_back(monkeypatch) -> None:
    """A non-redundant face removed with the redundant ones (as cdd's floating point can)
    is found by its LP and restored: the same cone as without the loss; a redundant row
    (here a copy of a face, scaled) stays out.
    """
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml")
    want = wrench_cone(p)
    real = cwc_mod.restore_dropped
    seen = []

    def lossy(before, before_lin, arr, ineq, lin, box):
        lost = int(ineq[0])  # cdd also drops a true face
        keep = [i for i in range(len(arr)) if i != lost]
        arr2 = arr[keep]
        ineq2 = np.array([keep.index(i) for i in ineq if i != lost], dtype=int)
        lin2 = [keep.index(i) for i in lin]
        before2 = np.vstack([before, 2.0 * arr[ineq[1]]])  # and a redundant copy
        out = real(before2, before_lin, arr2, ineq2, lin2, box)
        seen.append((len(arr2), len(out[0])))
        return out

    monkeypatch.setattr(cwc_mod, "restore_dropped", lossy)
    got = wrench_cone(p)
    assert seen and seen[0][1] == seen[0][0] + 1  # the lost face back, the copy not
    assert len(got.face) == len(want.face)
    assert _rows_match(got.face, want.face, 1e-9) <= 1e-9


@pytest.mark.parametrize("delta", [1e-4, 1e-6, 1e-8])
def test_a_dropped_face_nearly_parallel_to_a_kept_one_is_put_back(delta: float) -> None:
    """A dropped face ``w1 + delta w2 >= 0`` a mere ``delta`` rad from the kept ``w1 >= 0``
    is violated by ``2 delta`` in the box (at ``w1 = 0, w2 = -2, w6 = 2``), far beyond
    ``DROPPED_RTOL``: it is put back (an angle pre-filter ``1 - cos <= 1e-12`` let faces up
    to 1.4e-6 rad from a kept one escape); an exact copy of a kept row stays out.
    """
    from forcedist.distribution.planner.faces import restore_dropped

    rows = [np.r_[0.0, 1, 0, 0, 0, 0, 0], np.r_[0.0, 0, 0, 0, 0, 0, 1]]  # w1 >= 0, w6 >= 0
    for j in (1, 2, 3, 4):
        for sg in (1.0, -1.0):
            a = np.zeros(6)
            a[5], a[j] = 1.0, sg  # w6 >= |w_j|
            rows.append(np.r_[0.0, a])
    arr = np.array(rows)
    ineq = np.arange(len(arr))
    face = np.r_[0.0, 1.0, delta, 0, 0, 0, 0]
    before = np.vstack([arr, face, 3.0 * arr[1]])
    out, ineq2 = restore_dropped(before, set(), arr, ineq, [], 2.0)
    assert len(out) == len(arr) + 1 and np.array_equal(out[-1], face)
    assert list(ineq2) == list(range(len(arr) + 1))


def test_faces_that_hold_a_vertex_outside_the_polytope_are_refused() -> None:
    """A random three-contact stance with fn_max where cdd's double description itself lost
    faces (nothing for the redundancy removal to drop): the 77 faces held a wrench 4 % of
    the box outside the polytope, which the feasibility solve rejects.  Its faces' own
    vertices are now enumerated and each written as a combination of the generators: the
    stance is refused (SolverError), not answered with faces that are too loose.
    """
    rng = np.random.default_rng(709)
    n, k = int(rng.integers(2, 4)), int(rng.integers(3, 5))
    p = _random_stance(rng, n, k)
    p = p.replace(
        contacts=tuple(
            dataclasses.replace(c, fn_max=float(rng.uniform(20, 200))) for c in p.contacts
        )
    )
    with pytest.raises(fd.SolverError, match="outside the set"):
        wrench_cone(p)
