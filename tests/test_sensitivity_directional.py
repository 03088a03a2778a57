"""Distributor derivatives from its factorisations, and one-sided derivatives at degenerate
points (docs/design.md §36), against finite differences of ``solve``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import forcedist as fd
from forcedist.cones import cone_rows
from forcedist.distribution.fastpath import SOLVER_LABEL, LeastNorm

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
TIGHT = {"tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-13}


def _load(p: fd.DistributionProblem, w: np.ndarray) -> fd.DistributionProblem:
    """``p`` with the applied wrench ``w`` about its reference point."""
    return p.replace(body=fd.Body(mass=0.0, wrench=w, point=p.reference_point))


def _solve(p: fd.DistributionProblem, w: np.ndarray) -> fd.Solution:
    sol = fd.solve(_load(p, w), solver_options=TIGHT)
    assert sol.status == "optimal"
    return sol


def _central(p: fd.DistributionProblem, w: np.ndarray, d: np.ndarray, h: float) -> np.ndarray:
    fp, fm = _solve(p, w + h * d).forces, _solve(p, w - h * d).forces
    return (fp - fm).ravel() / (2 * h)


def _one_sided(p, sol: fd.Solution, d: np.ndarray, h: float) -> np.ndarray:
    return (_solve(p, sol.layout.w + h * d).forces - sol.forces).ravel() / h


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


# ----- Distributor: the closed-form route -----------------------------------------------
@pytest.mark.parametrize(
    ("name", "cone"),
    [
        ("hexapod_tripod_slope.toml", "exact"),
        ("quadruped_flat.toml", "pyramid"),
        ("humanoid_double_support.toml", "exact"),
    ],
)
def test_closed_form_jacobian_from_the_kept_factorisation(name: str, cone: str) -> None:
    p = fd.load_problem(PROBLEMS / name).with_cone(cone)
    dist = fd.Distributor(p)
    sol = dist.solve()
    assert dist.last_route == "closed-form" and sol.solver == SOLVER_LABEL
    s = dist.sensitivity(sol)
    assert s.ok and dist.kkt_cache.factorisations == 0  # no factorisation of its own
    J = s.jacobians["wrench"]
    ref = fd.solve(p, solver_options=TIGHT).sensitivity(inputs=("wrench",)).jacobians["wrench"]
    assert _rel(J, ref) <= 1e-9
    # exactly -F W⁻¹Gᵀ(G W⁻¹ Gᵀ)⁺ of the layout
    lay = sol.layout
    K = LeastNorm.of(lay).K
    assert np.allclose(J, -lay.force_map.reshape(-1, lay.nx) @ K, rtol=0, atol=1e-12)
    d = np.random.default_rng(1).normal(size=6) * [10, 10, 10, 1, 1, 1]
    h = 1e-5 * float(np.linalg.norm(lay.w)) / float(np.linalg.norm(d))
    assert _rel(J @ d, _central(p, lay.w, d, h)) <= 1e-6


# ----- Distributor: the solver route and its cache ----------------------------------------
def test_solver_route_caches_one_factorisation_per_active_set() -> None:
    """Pyramids: the KKT matrix depends on the active set only; twenty loads, one LU."""
    p = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml").with_cone("pyramid")
    dist = fd.Distributor(p, fast_path=False, polish="active-set")
    rng = np.random.default_rng(2)
    loads = [p.wrench * (1 + 0.01 * rng.uniform(-1, 1)) for _ in range(5)]
    for i, w in enumerate(loads):
        sol = dist.solve(w)
        assert dist.last_route == "solver"
        s = dist.sensitivity(sol)
        assert s.ok
        assert dist.kkt_cache.factorisations == 1 and dist.kkt_cache.hits == i
        ref = fd.solve(_load(p, w), solver_options=TIGHT).sensitivity(inputs=("wrench",))
        assert _rel(s.jacobians["wrench"], ref.jacobians["wrench"]) <= 1e-9
        assert np.allclose(s.forces, ref.forces, atol=1e-7)
    d = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
    h = 1e-4 * float(np.linalg.norm(w)) / float(np.linalg.norm(d))  # piecewise linear
    assert _rel(s.jacobians["wrench"] @ d, _central(p, w, d, h)) <= 1e-6
    dist.solve(positions=np.array([c.position for c in p.contacts]) + 0.01)
    assert not dist.kkt_cache.entries  # moved contacts: a new layout


def test_solver_route_with_curved_cones() -> None:
    """Active exact cones: the point is part of the key; a repeated call reuses it."""
    p = fd.load_problem(PROBLEMS / "three_finger_grasp.toml")
    dist = fd.Distributor(p)
    sol = dist.solve()
    assert dist.last_route == "solver"
    s1 = dist.sensitivity(sol)
    s2 = dist.sensitivity(sol)
    assert dist.kkt_cache.factorisations == 1 and dist.kkt_cache.hits == 1
    ref = sol.sensitivity(inputs=("wrench",)).jacobians["wrench"]
    assert _rel(s1.jacobians["wrench"], ref) <= 1e-9
    assert _rel(s2.jacobians["wrench"], ref) <= 1e-9
    w = sol.layout.w
    d = np.random.default_rng(3).normal(size=6) * [1, 1, 1, 0.05, 0.05, 0.05]
    assert _rel(ref @ d, _central(p, w, d, 1e-5)) <= 1e-5


# ----- directional derivatives at constructed degenerate points ---------------------------
def _weight_at(p: fd.DistributionProblem, com: list[float]) -> np.ndarray:
    F = p.wrench[:3]
    return np.r_[F, np.cross(np.asarray(com) - p.reference_point, F)]


def _foot(p: fd.DistributionProblem, foot: str) -> fd.DistributionProblem:
    """``p`` with RH made ``frictionless`` (mu = 0: the cone of two blocks, ``f_t = 0`` and
    ``fn >= 0``), a ``soft`` finger or a ``surface`` (a 8 cm x 6 cm sole), or kept (``point``).
    """
    cs = list(p.contacts)
    c = cs[3]
    kw = {"name": c.name, "normal": c.normal, "mu": c.mu}
    if foot == "frictionless":
        cs[3] = dataclasses.replace(c, mu=0.0)
    elif foot == "soft":
        cs[3] = fd.SoftFingerContact(position=c.position, torsion=0.02, **kw)
    elif foot == "surface":
        sq = [(0.04, 0.03), (-0.04, 0.03), (-0.04, -0.03), (0.04, -0.03)]
        verts = np.array([c.position + np.array([a, b, 0.0]) for a, b in sq])
        cs[3] = fd.SurfaceContact(vertices=verts, **kw)
    return p.replace(contacts=tuple(cs))


def _apex_point(
    cone: str, lateral: tuple[float, float] = (0.0, 0.0), foot: str = "point"
) -> tuple[fd.DistributionProblem, fd.Solution, np.ndarray]:
    """The quadruped with its centre of mass where the unloaded foot RH starts to load.

    Along ``w(t)`` from a centre of mass over three feet to the nominal one (plus a constant
    horizontal force ``lateral`` [N]) the load of RH is zero up to ``t*`` and grows after
    it.  ``t*`` is bracketed by bisection; without the horizontal force RH's load then
    grows linearly and ``t*`` is its extrapolated zero, with it the point returned is the
    unloaded end of the bracket (its force there is ~1e-20 N).
    """
    p = _foot(fd.load_problem(PROBLEMS / "quadruped_flat.toml").with_cone(cone), foot)
    extra = np.r_[lateral, 0.0, 0.0, 0.0, 0.0]
    wa, wb = _weight_at(p, [0.2, 0.1, 0.45]) + extra, p.wrench + extra
    i = [c.name for c in p.contacts].index("RH")

    def load(t: float) -> float:
        return float(np.linalg.norm(_solve(p, (1 - t) * wa + t * wb).forces[i]))

    lo, hi = 0.0, 1.0
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if load(mid) > 1e-8 else (mid, hi)
    t = lo
    if lateral == (0.0, 0.0):  # the load then grows linearly: extrapolate to its zero
        f1, f2 = load(hi + 1e-3), load(hi + 2e-3)
        t = hi + 1e-3 - f1 * 1e-3 / (f2 - f1)
    return p, _solve(p, (1 - t) * wa + t * wb), wb - wa


@pytest.mark.parametrize("cone", ["pyramid", "exact"])
def test_unloaded_contact_at_its_apex_one_sided(cone: str) -> None:
    """Vertical loads on flat ground: the foot starts to load inside its cone.

    Its multiplier passes through 0, so the whole cone is critical.
    """
    p, sol, d = _apex_point(cone)
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"apex"} and s.apex == ("RH",)
    assert not s.jacobians and s.directional_note == "offered"
    i = sol.contacts.index("RH")
    sides = []
    for sgn in (1.0, -1.0):
        dd = s.directional("wrench", sgn * d)
        # (the pieces are linear here; the solve at the degenerate point is accurate to
        # ~1e-5 N with pyramids, hence the long step)
        fdd = _one_sided(p, sol, sgn * d, 0.1 if cone == "pyramid" else 0.02)
        assert _rel(dd, fdd) <= 1e-5, (sgn, _rel(dd, fdd))
        sides.append(dd)
    # towards the nominal load RH leaves the apex; away from it RH stays unloaded
    assert np.linalg.norm(sides[0][3 * i : 3 * i + 3]) > 1.0
    assert np.linalg.norm(sides[1][3 * i : 3 * i + 3]) < 1e-8
    assert np.linalg.norm(sides[0] + sides[1]) > 1e-3 * np.linalg.norm(sides[0])  # differ


def test_apex_leaving_along_a_ray_of_a_circular_cone() -> None:
    """With a horizontal load the foot starts to carry load at its friction limit.

    Its multiplier meets the dual cone's boundary away from 0, and the critical face is the
    one ray of the cone opposite it.  After leaving, the force turns on the curved boundary,
    so the one-sided difference converges like ``h``; on the other side it is exact.
    """
    p, sol, d = _apex_point("exact", (60.0, 60.0))
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"apex"}
    i = sol.contacts.index("RH")
    up = s.directional("wrench", d)
    f = up[3 * i : 3 * i + 3]
    c = p.contacts[i]
    n = np.asarray(c.normal)
    fn = float(f @ n)
    assert abs(np.linalg.norm(f - fn * n) - c.mu * fn) <= 1e-6 * fn  # at its friction limit
    errs = [_rel(up, _one_sided(p, sol, d, h)) for h in (4e-3, 8e-4)]
    assert errs[1] <= 0.3 * errs[0] and errs[1] <= 2e-4, errs  # O(h)
    down = s.directional("wrench", -d)
    assert _rel(down, _one_sided(p, sol, -d, 4e-3)) <= 1e-6
    assert np.linalg.norm(down[3 * i : 3 * i + 3]) < 1e-8
    assert np.linalg.norm(up + down) > 1e-3 * np.linalg.norm(up)  # the two sides differ


def _facet_point() -> tuple[fd.DistributionProblem, fd.Solution, np.ndarray]:
    """The quadruped (pyramids) with a lateral load grown until a foot's least-norm force
    reaches a pyramid facet: the facet is active with a zero multiplier.

    The least-norm forces are affine in the load, so the load is found exactly from the
    closed form's factorisation (``x = -K w`` for ``min_norm``).
    """
    p = fd.load_problem(PROBLEMS / "quadruped_flat.toml").with_cone("pyramid")
    lay = fd.solve(p).layout
    K = LeastNorm.of(lay).K
    w0, dw = p.wrench, np.array([30.0, 12.0, 0.0, 0.0, 0.0, 0.0])
    x0, x1 = -K @ w0, -K @ dw
    best = np.inf
    for k, a in enumerate(lay.atoms):
        sl = slice(lay.offsets[k], lay.offsets[k] + a.size)
        for rows in cone_rows(a.mu, a.torsion, lay.cone):
            s0, s1 = rows.D @ x0[sl], rows.D @ x1[sl]
            ts = -s0[s1 < 0] / s1[s1 < 0]
            best = min(best, float(ts.min(initial=np.inf)))
    w = w0 + best * dw
    return p, _solve(p, w), dw


def test_weakly_active_face_one_sided() -> None:
    p, sol, d = _facet_point()
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"weakly_active"} and not s.jacobians
    sides = []
    for sgn in (1.0, -1.0):
        dd = s.directional("wrench", sgn * d)
        fdd = _one_sided(p, sol, sgn * d, 0.05)  # piecewise linear
        assert _rel(dd, fdd) <= 1e-5, (sgn, _rel(dd, fdd))
        sides.append(dd)
    # inward the least-norm rate -K d; outward the facet holds and the rate differs
    K = LeastNorm.of(sol.layout).K
    F = sol.layout.force_map.reshape(-1, sol.layout.nx)
    assert _rel(sides[1], F @ (K @ d)) <= 1e-6
    assert np.linalg.norm(sides[0] + sides[1]) > 1e-3 * np.linalg.norm(sides[0])


def _two_fingers() -> tuple[fd.DistributionProblem, np.ndarray]:
    """Two point contacts squeezing a body: G has rank 5 (no moment about their line)."""
    c1 = fd.PointContact(name="a", position=[0.05, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], mu=0.8)
    c2 = fd.PointContact(name="b", position=[-0.05, 0.0, 0.0], normal=[1.0, 0.0, 0.0], mu=0.8)
    f = np.array([[-20.0, 1.0, 3.0], [20.0, 2.0, 4.0]])
    w = -(np.r_[f.sum(0), np.cross(c1.position, f[0]) + np.cross(c2.position, f[1])])
    p = fd.DistributionProblem(contacts=(c1, c2), body=fd.Body(mass=0.0, wrench=w))
    return p, w


def test_dependent_rows_directional_inside_the_range() -> None:
    p, w = _two_fingers()
    dist = fd.Distributor(p)
    sol = dist.solve()
    assert sol.status == "optimal"
    s = dist.sensitivity(sol)
    ref = fd.solve(p, solver_options=TIGHT).sensitivity(inputs=("wrench",))
    for sens in (s, ref):
        assert "dependent" in {x.kind for x in sens.degenerate} and not sens.jacobians
    G = sol.layout.G
    U, _, _ = np.linalg.svd(G)
    inside = U[:, :5] @ np.random.default_rng(5).normal(size=5) * 10
    off = U[:, 5]  # the moment about the fingers' line
    fdd = _central(p, w, inside, 1e-4)
    for sens in (s, ref):
        dd = sens.directional("wrench", inside)
        assert _rel(dd, fdd) <= 1e-5
        assert _rel(sens.directional("wrench", -inside), -fdd) <= 1e-5  # two-sided here
        with pytest.raises(fd.InputError, match=r"range|feasible"):
            sens.directional("wrench", off)


@pytest.mark.parametrize(
    ("cone", "lateral", "foot"),
    [
        ("exact", (0.0, 0.0), "frictionless"),
        ("exact", (60.0, 60.0), "frictionless"),
        ("pyramid", (0.0, 0.0), "frictionless"),
        ("pyramid", (60.0, 60.0), "frictionless"),
        ("exact", (0.0, 0.0), "soft"),
        ("exact", (60.0, 60.0), "surface"),
    ],
)
def test_apex_of_cones_of_several_blocks_and_of_soft_and_surface_feet(
    cone: str, lateral: tuple[float, float], foot: str
) -> None:
    """RH frictionless (its cone two blocks: ``f_t = 0``, ``fn >= 0``), a soft finger or a
    surface where it starts to load: ``apex`` on RH, both one-sided derivatives against
    one-sided differences of ``solve``, and the branch enumeration against the conic route.

    With a horizontal load the frictionless foot's multiplier has a tangential part that its
    zero block ignores: on the dual cone's boundary (``g_n = 0``), not outside it.
    """
    p, sol, d = _apex_point(cone, lateral, foot)
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"apex"} and s.apex == ("RH",)
    assert {x.where for x in s.degenerate} == {"RH"} and s.directional_note == "offered"
    assert all("on the boundary" in x.detail for x in s.degenerate)
    lay = sol.layout
    i = sol.contacts.index("RH")
    atoms = [k for k in range(len(lay.atoms)) if lay.atom_contact[k] == i]
    blocks = {len(cone_rows(lay.atoms[k].mu, lay.atoms[k].torsion, lay.cone)) for k in atoms}
    assert blocks == ({2} if foot == "frictionless" else {1})  # the case is reached
    assert s.one_sided is not None
    sides = []
    for sgn in (1.0, -1.0):
        dd = s.directional("wrench", sgn * d)
        if foot == "surface" and sgn > 0:  # the sole starts at its friction limit: curved,
            # the one-sided difference converges like h (as along a circular cone's ray)
            errs = [_rel(dd, _one_sided(p, sol, d, h)) for h in (4e-3, 8e-4)]
            assert errs[1] <= 0.3 * errs[0] and errs[1] <= 2e-4, errs
        else:
            fdd = _one_sided(p, sol, sgn * d, 0.02)
            assert _rel(dd, fdd) <= 1e-5, (sgn, _rel(dd, fdd))
        conic = s.one_sided("wrench", sgn * d, route="conic")
        assert _rel(conic, dd) <= 1e-6
        sides.append(dd)
    assert np.linalg.norm(sides[0][3 * i : 3 * i + 3]) > 1.0  # RH leaves its apex
    assert np.linalg.norm(sides[1][3 * i : 3 * i + 3]) < 1e-8  # RH stays unloaded
    if foot == "frictionless":  # its force stays normal
        n = np.asarray(p.contacts[i].normal)
        f = sides[0][3 * i : 3 * i + 3]
        assert np.linalg.norm(f - (f @ n) * n) <= 1e-9 * np.linalg.norm(f)


def _wall(facets: int = 5) -> fd.DistributionProblem:
    """The tripod with a wall contact whose normal is 1e-4 off -x (``||x × n|| = 1e-4``,
    within 1e-3 of the default frame's switch), ``facets``-facet pyramids (odd: a frame
    turned by 180° is a different pyramid).
    """
    p = _tripod_pyramid(facets)
    wall = fd.PointContact(name="wall", position=[0.6, 0.0, 0.3], normal=[-1, 6e-5, 8e-5], mu=0.5)
    return p.replace(contacts=(*p.contacts, wall))


def _tripod_pyramid(facets: int) -> fd.DistributionProblem:
    p = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    return p.with_cone(fd.ConeSpec("pyramid", facets))


def _moved(sol: fd.Solution, name: str, theta: np.ndarray, h: float, d: np.ndarray) -> np.ndarray:
    """One-sided difference quotient of ``solve`` along input ``name`` [N per unit]."""
    from forcedist.distribution.planner.sensitivity import perturbed

    lay = sol.layout
    if name == "wrench":
        moved = _solve(lay.problem, lay.w + h * d)
    else:
        q = perturbed(lay, **{name: theta + h * d}).problem
        moved = fd.solve(q, solver_options=TIGHT)
    assert moved.status == "optimal"
    return (moved.forces - sol.forces).ravel() / h


def test_frame_switch_keeps_the_other_jacobians_and_one_side_of_the_normals() -> None:
    """At a pyramid frame near its switch: Jacobians in the wrench, positions and mu; for
    the normals the side that keeps the frame rule, and a refusal of the side that crosses.
    All against one-sided differences of ``solve``.
    """
    from forcedist.distribution.planner.sensitivity import _inputs

    sol = fd.solve(_wall(), solver_options=TIGHT)
    assert sol.status == "optimal" and np.linalg.norm(sol.forces[-1]) > 1.0  # the wall pushes
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"frame_switch"} and not s.ok
    assert set(s.jacobians) == {"wrench", "positions", "mu"}
    assert "frame_switch" in s.directional_note and "normals one-sided" in s.headline
    lay = sol.layout
    base = {**_inputs(lay), "wrench": lay.w}
    rng = np.random.default_rng(9)
    for name in ("wrench", "positions", "mu"):
        d = rng.normal(size=base[name].shape)
        h = 1e-6 * (float(np.linalg.norm(lay.w)) if name == "wrench" else 1.0)
        J = s.jacobians[name]
        for sgn in (1.0, -1.0):
            fdd = _moved(sol, name, base[name], h, sgn * d)
            assert _rel(sgn * J @ d.ravel(), fdd) <= 1e-5, (name, sgn, _rel(J @ d.ravel(), fdd))
    # normals: the wall's normal turned away from x keeps world x for t1 (the others: any)
    D = np.zeros_like(base["normals"])
    D[:-1] = 0.3 * rng.normal(size=(len(D) - 1, 3))
    D[-1] = [0.0, 0.6, 0.8]
    dd = s.directional("normals", D)
    assert _rel(dd, _moved(sol, "normals", base["normals"], 1e-6, D)) <= 1e-5
    with pytest.raises(fd.InputError, match="jump") as err:
        s.directional("normals", -D)  # towards x: across the switch
    assert err.value.field == "contact 'wall'.normal"
    # across it the quotient is the frame's jump over the step, not a derivative
    jump = _moved(sol, "normals", base["normals"], 2e-4, -D)
    assert np.linalg.norm(jump) > 100 * np.linalg.norm(dd)


def test_frame_switch_at_a_normal_along_x() -> None:
    """The grasp's thumb has ``n = -x``: world y is in force, and any turn of the normal
    crosses the switch within ~1e-6; only directions along the normal (no turn) keep it.
    """
    from forcedist.distribution.planner.sensitivity import _inputs

    p = fd.load_problem(PROBLEMS / "three_finger_grasp.toml").with_cone("pyramid")
    sol = fd.solve(p, solver_options=TIGHT)
    s = sol.sensitivity()
    assert {x.kind for x in s.degenerate} == {"frame_switch"}
    assert set(s.jacobians) == {"wrench", "positions", "mu"}
    assert "frame_switch" in s.directional_note and s.to_dict()["directional"]
    with pytest.raises(fd.InputError, match="jump") as err:
        s.directional("normals", np.ones((len(p.contacts), 3)))
    assert err.value.field == "contact 'thumb'.normal"
    base = _inputs(sol.layout)["normals"]
    D = 0.3 * np.random.default_rng(4).normal(size=base.shape)
    D[0] = 0.5 * base[0]  # the thumb's normal scaled: it does not turn
    dd = s.directional("normals", D)
    assert _rel(dd, _moved(sol, "normals", base, 1e-6, D)) <= 1e-5
    # a value objective has no force derivative at all
    with pytest.raises(fd.InputError):
        fd.solve(p, objective="max_margin").sensitivity().directional("wrench", np.ones(6))


def test_bound_pinned_at_a_tripod_is_dependent_and_one_sided() -> None:
    """An ``fn_max`` at the optimal normal force of a tripod: dependent rows.

    The bound row depends on the equilibrium rows (statically determinate normal forces).
    Loads that lower that force leave the bound (derivative given); loads that raise it
    leave the feasible set (refused).
    """
    p = fd.load_problem(PROBLEMS / "hexapod_tripod_slope.toml")
    sol = fd.solve(p, solver_options=TIGHT)
    cs = list(p.contacts)
    cs[0] = dataclasses.replace(cs[0], fn_max=float(sol.metrics.normal[0]))
    q = p.replace(contacts=tuple(cs))
    pinned = fd.solve(q, solver_options=TIGHT)
    s = pinned.sensitivity()
    assert "dependent" in {x.kind for x in s.degenerate} and not s.jacobians
    assert s.one_sided is not None, s.directional_note  # sign-consistent multipliers exist
    J = sol.sensitivity(inputs=("wrench",)).jacobians["wrench"]
    n0 = np.asarray(p.contacts[0].normal)
    rate = n0 @ J[0:3]  # d fn_0 / d w of the unbounded problem
    down = -rate / np.linalg.norm(rate) * 10
    dd = s.directional("wrench", down)
    assert _rel(dd, _one_sided(q, pinned, down, 1e-2)) <= 1e-5
    with pytest.raises(fd.InputError):
        s.directional("wrench", -down)


def test_directional_route_is_checked() -> None:
    """An unknown ``route`` of the directional problem is refused, not taken as ``auto``."""
    _, sol, d = _facet_point()
    s = sol.sensitivity()
    assert s.one_sided is not None
    with pytest.raises(fd.InputError, match="unknown route"):
        s.one_sided("wrench", d, route="exact")
