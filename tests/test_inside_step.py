"""The dual Newton polish's inside step (docs/design.md §30.7).

Where the interior-point solver's equilibrium multipliers put every atom inside its cone,
the Newton step from them lands on the weighted least-norm point; the polish then takes
that step in closed form (``ClosedFormKernel``) instead of iterating.  Checked: the step is
taken on such loads at every scale (a spy on the kernel), its answers are the fast path's
closed form bit for bit and the independent active-set polish's to 1e-9, they pass the
independent check of ``reference.py`` and carry the polish's label and settings; a refused
step falls back to Newton; loads whose start leaves a cone never take it; both routes of
``DualNewton.projects_inside`` agree with the definition.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS
from test_dual_newton import _stance, _with_load
from test_dual_route import _kkt_multipliers, _push

import forcedist as fd
from forcedist import dual_newton
from forcedist.distribution import solver as fsolver
from forcedist.layout import Layout

QUAD = PROBLEMS / "quadruped_flat.toml"
POLISHED = f"clarabel + {fsolver.POLISH_LABEL}"


def _spy(obj: object, name: str) -> list:
    """Record the results of ``obj.name``'s calls (an instance attribute shadows the method)."""
    calls: list = []
    orig = getattr(obj, name)

    def wrapped(*args, **kwargs):
        out = orig(*args, **kwargs)
        calls.append(out)
        return out

    setattr(obj, name, wrapped)
    return calls


def _inside(d: fd.Distributor) -> fsolver.ClosedFormKernel:
    polisher = d._polisher
    assert polisher is not None and polisher.inside is not None
    return polisher.inside


@pytest.mark.parametrize("load", [1e-3, 1.0, 1e6])
@pytest.mark.parametrize("length", [1e-3, 1.0, 1e3])
def test_inside_loads_take_the_closed_form_step(load, length):
    """Pushes of 5 % of the weight (the least-norm point inside every cone), loads
    1e-3..1e6, lengths 1e-3..1e3: every load takes the inside step, its answer is the
    closed form's exactly and the active-set polish's to 1e-9, a KKT point that
    ``reference.py`` accepts, labelled as the polish with its loose settings.
    """
    import reference as ref
    import strategies as strat

    p = strat.scale_problem(fd.load_problem(QUAD), load, length)
    off = fd.Distributor(p, fast_path=False)
    on = fd.Distributor(p)
    act = fd.Distributor(p, fast_path=False, polish="active-set")
    calls = _spy(_inside(off), "solve")
    for k, th in enumerate(np.linspace(0.0, 6.0, 6)):
        w = _push(p, 0.05, th)
        got, closed, want = off.solve(wrench=w), on.solve(wrench=w), act.solve(wrench=w)
        assert len(calls) == k + 1 and calls[-1] is got  # the inside step, on every load
        assert on.last_route == "closed-form" and off.last_route == "solver"
        assert got.status == "optimal" and got.solver == POLISHED
        assert got.message == fsolver.POLISH_MESSAGE
        assert got.info["solves"] == 1 and got.info["newton_iterations"] == 1
        assert got.info["complementarity"] == 0.0
        assert got.info["solver_settings"]["tol_gap_abs"] == fsolver.START_GAP
        assert got.solve_time_s > 0.0
        assert got.x is not None and closed.x is not None
        np.testing.assert_array_equal(got.x, closed.x)
        np.testing.assert_array_equal(got.equilibrium_duals, closed.equilibrium_duals)
        scale = np.abs(want.forces).max()
        np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)
        assert _kkt_multipliers(got)
        v = ref.check_distribution(ref.Geometry.of(_with_load(p, w)), got)
        assert v.ok(), v.describe()


def test_a_refused_inside_step_falls_back_to_newton():
    """A step the closed form's test refuses (forced here) goes on as Newton from the
    solver's multipliers: the same optimum, still the polish's answer.
    """
    p = fd.load_problem(QUAD)
    off = fd.Distributor(p, fast_path=False)
    polisher = off._polisher
    assert polisher is not None
    kernel = _inside(off)
    refused = []
    kernel.solve = lambda layout: refused.append(layout) and None
    newton = _spy(polisher.newton, "solve_one")
    w = _push(p, 0.05, 1.0)
    got = off.solve(wrench=w)
    want = fd.Distributor(p).solve(wrench=w)
    assert len(refused) == 1 and len(newton) == 1
    assert got.status == "optimal" and got.solver == POLISHED
    assert got.info["newton_iterations"] >= 1
    scale = np.abs(want.forces).max()
    np.testing.assert_allclose(got.forces, want.forces, rtol=0, atol=1e-9 * scale)


def test_loads_leaving_a_cone_never_take_the_step():
    """Pushes of 38 % of the weight (some atom on its cone's boundary at the optimum):
    the solver's multipliers project some atom outside, so Newton iterates.
    """
    p = fd.load_problem(QUAD)
    off = fd.Distributor(p, fast_path=False)
    calls = _spy(_inside(off), "solve")
    for th in np.linspace(0.0, 6.0, 8):
        got = off.solve(wrench=_push(p, 0.38, th))
        assert got.status == "optimal" and got.solver == POLISHED
        assert got.info["newton_iterations"] >= 1
    assert not calls


def test_the_step_is_only_the_polish_of_a_loose_start_with_the_fast_path_off():
    """With the fast path on, the closed form has already refused the polished load; with
    a named solver or solver settings, the polish is of that solver's answer (Newton from
    its multipliers, at its tolerances): no inside step.  Nor has a layout the dual Newton
    method does not cover any polish of this kind.
    """
    p = fd.load_problem(QUAD)
    on = fd.Distributor(p)
    assert on._polisher is not None and on._polisher.inside is None
    w = _push(p, 0.05, 1.0)
    for named in (
        fd.Distributor(p, fast_path=False, solver="clarabel"),
        fd.Distributor(p, fast_path=False, solver_options={"max_iter": 100}),
    ):
        assert named._polisher is not None and named._polisher.inside is None
        got = named.solve(wrench=w)
        assert got.status == "optimal" and got.solver == POLISHED
        assert got.info["solver_settings"]["tol_gap_abs"] == 1e-10  # (not loosened)
    pyr = fd.Distributor(p.with_cone(fd.ConeSpec("pyramid", 8, "inner")), fast_path=False)
    assert pyr._polisher is None


@pytest.mark.parametrize("kind", ["ring", "two", "colinear", "apex", "wide"])
def test_projects_inside_routes_agree_with_the_definition(kind, monkeypatch):
    """``projects_inside`` on both routes (Python floats up to ``ONE_ATOMS`` atoms, numpy
    beyond) against ``||v_t|| <= mu v_n``, ``v_k = -G_kᵀλ / (2 c_k)``, at the least-norm
    duals (inside where the closed form hits), random multipliers and NaN.
    """
    if kind == "wide":  # more atoms than ONE_ATOMS
        th = np.linspace(0.0, 2 * np.pi, dual_newton.ONE_ATOMS + 12, endpoint=False)
        contacts = tuple(
            fd.PointContact(
                name=f"c{i}",
                position=np.array([np.cos(t), np.sin(t), 0.0]),
                normal=np.array([0.0, 0.0, 1.0]),
                mu=0.5,
            )
            for i, t in enumerate(th)
        )
        p = fd.DistributionProblem(contacts=contacts, body=fd.Body(mass=10.0))
    else:
        p = _stance(kind, 0.6, 3)
    lay = Layout(p)
    dn = dual_newton.DualNewton.of(lay)
    assert dn is not None
    G = np.asarray(dn.G)
    c = dn.c
    mu = dn.mu[:, 0]

    def definition(lam: np.ndarray) -> bool:
        v = (-(G.T @ lam) / (2.0 * np.repeat(c, 3))).reshape(-1, 3)
        return bool(np.all(np.hypot(v[:, 0], v[:, 1]) <= mu * v[:, 2]))

    rng = np.random.default_rng(7)
    lams = [fsolver.LeastNorm.of(lay).Y @ p.wrench] + [rng.normal(size=6) for _ in range(40)]
    results = []
    for lam in lams:
        want = definition(lam)
        results.append(want)
        assert dn.projects_inside(lam) == want
        monkeypatch.setattr(dual_newton, "ONE_ATOMS", 0 if dn.m <= 48 else 10_000)
        dn.__dict__.pop("_one", None)
        assert dn.projects_inside(lam) == want
        monkeypatch.undo()
    assert not all(results)
    # both answers reached; no multipliers put the apex stance's ceiling contact and the
    # three floor contacts inside together (its floor's moment rows cancel over the ring)
    assert any(results) == (kind != "apex")
    assert not dn.projects_inside(np.full(6, np.nan))


def test_the_route_agreement_strategy_reaches_the_inside_step():
    """The loads of ``test_newton_polish.test_polished_answers_equal_the_active_set_route``
    (which compares this polish with the active-set route at every scale) take the inside
    step on some stances, and Newton on others.
    """
    from test_dual_newton import _loads

    steps = iterated = 0
    for kind in ("ring", "two", "colinear"):
        for seed in range(4):
            base = _stance(kind, 0.6, seed)
            d = fd.Distributor(base, fast_path=False)
            assert d._polisher is not None
            calls = _spy(_inside(d), "solve")
            newton = _spy(d._polisher.newton, "solve_one")
            for w in _loads(base, 0.6, 1.0, seed):
                d.solve(wrench=w)
            steps += sum(c is not None for c in calls)  # steps taken (not refused)
            iterated += sum(r is not None for r in newton)  # loads Newton certified
    assert steps > 0 and iterated > 0


def test_moved_contacts_move_the_inside_step():
    """After ``positions=``/``normals=`` the inside step is the moved layout's closed form:
    the answer is a fresh Distributor's (fast path on) on the moved problem, bit for bit.
    """
    p = fd.load_problem(QUAD)
    d = fd.Distributor(p, fast_path=False)
    w = _push(p, 0.05, 2.0)
    d.solve(wrench=w)
    pos = np.array([c.position for c in p.contacts]) * np.array([1.3, 0.8, 1.0])
    nrm = np.array([c.normal for c in p.contacts]) + np.array([0.05, -0.03, 0.0])
    old = d._polisher
    assert old is not None and old._inside_of is not None
    calls = _spy(_inside(d), "solve")  # (the old kernel: replaced by the move)
    got = d.solve(wrench=w, positions=pos, normals=nrm)
    assert not calls and d._polisher is not None and d._polisher is not old
    assert d._polisher._inside_of is not None and d._polisher._inside_of[0] is not old._inside_of[0]
    fresh = fd.Distributor(d.problem)
    want = fresh.solve(wrench=w)
    assert fresh.last_route == "closed-form" and got.solver == POLISHED
    assert got.info["newton_iterations"] == 1 and got.x is not None and want.x is not None
    np.testing.assert_array_equal(got.x, want.x)
