"""Review of the lean solver route (docs/design.md §30.7): its start, programs and labels.

A loose start that ends short of full accuracy is used as the general route's result (not
solved again); the direct program of point atoms equals ``ProgramBuilder``'s on layouts
of mixed point, surface and soft-finger contacts, bounds and pyramids; the fresh one-shot
route (uniform start scaling, one-column polish above 48 atoms) gives the active-set
route's statuses and forces at loads 1e-3..1e6, lengths 1e-3..1e3 and mu 1e-3..50.
"""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import strategies as strat
from test_dual_newton import _loads
from test_performance_lean import _generic_min_norm, _ring, assert_same_program, both_polishes

import forcedist as fd
from forcedist.contacts import Atom, new_atom
from forcedist.distribution import solver as fsolver
from forcedist.distribution.objectives import get_objective
from forcedist.layout import Layout

POLISHED = f"clarabel + {fsolver.POLISH_LABEL}"


def test_a_start_short_of_full_accuracy_is_solved_once(monkeypatch):
    """A loose start that stops early (here: two iterations allowed) is solve_kept's own
    result: one loose solve, then the recovery's full-tolerance one, then the polish.
    """
    from forcedist.backends import clarabel_backend as cb

    real_settings, real_new = cb.start_settings, cb._new_solver
    gaps: list[float] = []

    def short(settings, gap):
        return {**real_settings(settings, gap), "max_iter": 2}

    def counting(program, cones, settings):
        gaps.append(float(settings["tol_gap_abs"]))
        return real_new(program, cones, settings)

    monkeypatch.setattr(cb, "start_settings", short)
    monkeypatch.setattr(cb, "_new_solver", counting)
    p = _ring(6, 0.6, 1)
    fsolver.clear_structures()
    got = fd.solve(p, fast_path=False)
    assert gaps.count(fsolver.START_GAP) == 1, gaps
    monkeypatch.undo()
    want = fd.solve(p, fast_path=False, polish="active-set")
    assert got.status == want.status == "optimal"
    np.testing.assert_allclose(got.forces, want.forces, atol=1e-6 * np.abs(want.forces).max())
    fsolver.clear_structures()


def _mixed(seed: int) -> fd.DistributionProblem:
    """1-6 point, surface and soft-finger contacts; some axis-aligned (zeros in G), mixed
    mu (0 included), some fn bounds, some pyramids; scaled to extreme loads and lengths.
    """
    rng = np.random.default_rng(seed)
    cs = []
    for i in range(int(rng.integers(1, 7))):
        kind = rng.choice(["point", "point", "surface", "soft"])
        axis = rng.random() < 0.4
        nrm = np.array([0.0, 0.0, 1.0]) if axis else rng.normal(size=3) + np.array([0.0, 0.0, 2.0])
        nrm = nrm / np.linalg.norm(nrm)
        pos = np.round(rng.normal(size=3), 1) if axis else rng.normal(size=3)
        mus = [1e-3, 0.3, 0.6, 50.0, 0.0] if rng.random() < 0.3 else [0.3, 0.6]
        kw: dict = {"name": f"c{i}", "normal": nrm, "mu": float(rng.choice(mus))}
        if rng.random() < 0.1:
            kw["fn_max"] = 100.0
        if rng.random() < 0.1:
            kw["fn_min"] = float(rng.choice([0.0, 0.1]))
        if kind == "point":
            cs.append(fd.PointContact(position=pos, **kw))
        elif kind == "soft":
            cs.append(fd.SoftFingerContact(position=pos, torsion=0.01, **{**kw, "mu": 0.5}))
        else:
            t = np.cross(nrm, [1.0, 0.0, 0.0])
            t /= np.linalg.norm(t)
            u = np.cross(nrm, t)
            verts = pos + 0.1 * np.array([t + u, t - u, -t - u, -t + u])
            cs.append(fd.SurfaceContact(vertices=verts, **kw))
    p = fd.DistributionProblem(contacts=tuple(cs), body=fd.Body(mass=1.0, com=np.zeros(3)))
    if rng.random() < 0.2:
        p = p.with_cone("pyramid")
    load, length = (float(rng.choice([1e-3, 1.0, 1e6])) for _ in range(2))
    return strat.scale_problem(p, load, length * 1e3 if length > 1 else length)


def test_point_programs_equal_the_builders_on_mixed_layouts():
    """MinNorm's program is the builder's, entry for entry, on every mixed layout; the
    direct route is taken on some (surface-only and point layouts) and refused on others.
    """
    taken = 0
    kinds: collections.Counter = collections.Counter()
    for seed in range(120):
        lay = Layout(_mixed(seed))
        direct = lay.point_admissible() is not None
        taken += direct
        if direct:
            kinds.update({type(c).__name__ for c in lay.contacts})
        got = get_objective("min_norm").build(lay, {})
        want = _generic_min_norm(lay)
        assert_same_program(got, want)
    assert 10 <= taken < 120
    assert {"PointContact", "SurfaceContact"} <= set(kinds)


def test_the_fresh_route_at_extreme_scales_matches_the_active_set_route():
    """Fresh one-shot solves (the uniform start, the one-column polish at 60 atoms): each
    status is the active-set route's, optimal forces agree to 1e-5 of the largest, and the
    polish label is reached with 4 and with 60 atoms (the one-column polish).
    """
    routes: collections.Counter = collections.Counter()
    for seed, (n, mu, load, length) in enumerate(
        [(4, 1e-3, 1e6, 1e3), (60, 50.0, 1e-3, 1e-3), (60, 1e-3, 1.0, 1e3), (5, 50.0, 1e6, 1e-3)]
    ):
        base = strat.scale_problem(_ring(n, mu, seed), load, length)
        for w in _loads(base, mu, length, seed)[:4]:
            got, want = both_polishes(base, w)
            routes[(n > 48, got.solver, got.status)] += 1
            assert got.status == want.status
            if got.status == "optimal":
                scale = np.abs(want.forces).max()
                np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-5 * scale)
                assert got.check().passed
    fsolver.clear_structures()
    assert routes[(True, POLISHED, "optimal")] > 0 and routes[(False, POLISHED, "optimal")] > 0


def test_an_infeasible_loose_start_is_counted_as_not_taken():
    """A load the loose start calls infeasible: the full solve decides (infeasible, as the
    active-set route), one solve more is counted and ``polish_refused`` is set (no polish
    was tried: the start's answer was not taken).
    """
    p = _ring(6, 0.6, 1)
    q = p.replace(body=fd.Body(mass=0.0, point=p.reference_point, wrench=-p.wrench))
    fsolver.clear_structures()
    got = fd.solve(q, fast_path=False)
    want = fd.solve(q, fast_path=False, polish="active-set")
    assert got.status == want.status == "infeasible"
    assert got.info["solves"] == want.info["solves"] + 1 and got.info["polish_refused"]
    assert "polish_refused" not in want.info
    fsolver.clear_structures()


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Pair(fd.PointContact):
    """A contact of two point atoms 0.1 either side of its position along x."""

    def atoms(self) -> list[Atom]:
        return [new_atom(self.position + d, self.frame, self.mu) for d in (_DX, -_DX)]


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Nothing(fd.PointContact):
    """A contact of no atoms (it carries no force)."""

    def atoms(self) -> list[Atom]:
        return []


_DX = np.array([0.1, 0.0, 0.0])


def test_as_many_atoms_as_contacts_is_not_one_atom_each():
    """A contact of no atoms beside one of two: two atoms, two contacts, but both atoms are
    the second contact's; its force map, bound and answer say so (the block-by-block
    construction of one point atom per contact must not be taken).
    """
    up = np.array([0.0, 0.0, 1.0])
    cs = (
        _Nothing(name="a", position=np.array([-1.0, 0.0, 0.0]), normal=up, mu=0.5),
        _Pair(name="b", position=np.array([0.0, 0.0, 0.0]), normal=up, mu=0.5, fn_max=50.0),
    )
    p = fd.DistributionProblem(contacts=cs, body=fd.Body(mass=1.0, com=np.zeros(3)))
    lay = Layout(p)
    assert lay.atom_contact == [1, 1]
    F = lay.force_matrix.toarray()
    np.testing.assert_array_equal(F, lay._aggregate_csr(lay._frames.ravel()).toarray())
    assert not F[:3].any()
    sol = fd.solve(p, fast_path=False)
    assert sol.status == "optimal"
    weight = -p.wrench[:3]  # [N] the body's weight, carried by "b" alone
    np.testing.assert_allclose(sol.forces[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(sol.forces[1], weight, atol=1e-6 * np.abs(weight).max())


def test_a_refused_polish_at_extreme_scales_is_the_active_set_answer_counted_twice():
    """The unloaded apex contact at mu 1e-3, loads and lengths 1e-3 and 1e6 / 1e3: the
    polish refuses some loose starts; those answers are the active-set route's, with the
    refused solve counted (``info["solves"]`` one more, ``polish_refused``).
    """
    from test_dual_newton import _stance

    refused = 0
    for seed, load, length in ((138, 1e-3, 1e-3), (7, 1e6, 1e3)):
        base = strat.scale_problem(_stance("apex", 1e-3, seed), load, length)
        for w in _loads(base, 1e-3, length, seed):
            q = base.replace(body=fd.Body(mass=0.0, point=base.reference_point, wrench=w))
            fsolver.clear_structures()
            got = fd.solve(q, fast_path=False)
            if not got.info.get("polish_refused"):
                continue
            want = fd.solve(q, fast_path=False, polish="active-set")
            assert got.status == want.status
            assert got.info["solves"] == want.info["solves"] + 1
            if got.status == "optimal":
                refused += 1
                assert got.solver == want.solver == "clarabel"
                scale = np.abs(want.forces).max()
                np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)
    fsolver.clear_structures()
    assert refused >= 4
