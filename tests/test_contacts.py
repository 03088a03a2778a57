"""Contact models, frames, cones and the grasp map."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_problem, seeds
from hypothesis import given, settings

import forcedist as fd
from forcedist.cones import ConeSpec, cone_generators, cone_rows, in_cone, in_dual_cone
from forcedist.contacts import contact_frame
from forcedist.layout import Layout
from forcedist.wrench import atom_wrench_matrix


def test_frame_convention():
    R = contact_frame(np.array([0.0, 0.0, 1.0]))
    assert np.allclose(R, np.eye(3))
    # x parallel to n: t1 from world y
    R = contact_frame(np.array([1.0, 0.0, 0.0]))
    assert np.allclose(R[:, 0], [0, 1, 0]) and np.allclose(R[:, 2], [1, 0, 0])
    assert np.allclose(R[:, 1], np.cross(R[:, 2], R[:, 0]))
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_normals_are_normalised_and_bad_ones_rejected():
    c = fd.PointContact(name="a", position=[0, 0, 0], normal=[0, 0, 2.0], mu=0.5)
    assert np.allclose(c.normal, [0, 0, 1])
    with pytest.raises(fd.InputError) as err:
        fd.PointContact(name="a", position=[0, 0, 0], normal=[0, 0, 0], mu=0.5)
    assert err.value.field.endswith("normal")
    with pytest.raises(fd.InputError, match="finite"):
        fd.PointContact(name="a", position=[0, 0, 0], normal=[0, np.nan, 1], mu=0.5)
    with pytest.raises(fd.InputError, match="mu"):
        fd.PointContact(name="a", position=[0, 0, 0], normal=[0, 0, 1], mu=-0.1)
    with pytest.raises(fd.InputError, match="fn_max"):
        fd.PointContact(name="a", position=[0, 0, 0], normal=[0, 0, 1], mu=0.5, fn_min=5, fn_max=1)
    with pytest.raises(fd.InputError, match="position"):
        fd.PointContact(name="a", position=[0, 0], normal=[0, 0, 1], mu=0.5)


def test_surface_validation_and_centroid():
    sq = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], dtype=float) * 0.1
    s = fd.SurfaceContact(name="s", vertices=sq + np.array([0.5, 0, 0]), normal=[0, 0, 1], mu=0.5)
    assert np.allclose(s.position, [0.5, 0, 0])
    with pytest.raises(fd.InputError, match="convex"):
        fd.SurfaceContact(name="s", vertices=sq[[0, 2, 1, 3]], normal=[0, 0, 1], mu=0.5)
    with pytest.raises(fd.InputError, match="plane"):
        lifted = sq + np.array([[0, 0, 0.05], [0, 0, 0], [0, 0, 0], [0, 0, 0]])
        fd.SurfaceContact(name="s", vertices=lifted, normal=[0, 0, 1], mu=0.5)


def test_grasp_map_equals_pinocchio_force_action():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        p = rng.normal(size=3)
        o = rng.normal(size=3)
        gamma = 0.02
        atom = fd.SoftFingerContact(name="a", position=p, normal=n, mu=0.5, torsion=gamma).atoms()[
            0
        ]
        M = atom_wrench_matrix(atom, o)
        x = rng.normal(size=4)
        # a force (ft1, ft2, fn) and a moment m about n, expressed in the contact frame
        local = pin.Force(x[:3], np.array([0.0, 0.0, x[3]]))
        placement = pin.SE3(atom.frame, p - o)  # contact frame seen from a frame at o
        expected = placement.act(local).vector
        assert np.allclose(M @ x, expected, atol=1e-12)
        assert np.allclose(M[:, :3], placement.toDualActionMatrix()[:, :3], atol=1e-12)


@settings(max_examples=50)
@given(seeds)
def test_pyramids_inner_inside_exact_inside_outer(seed):
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.1, 1.5)
    k = int(rng.integers(3, 12))
    torsion = None if seed % 2 else rng.uniform(0.005, 0.05)
    inner, outer = ConeSpec("pyramid", k, "inner"), ConeSpec("pyramid", k, "outer")
    exact = ConeSpec()
    for rays, spec in (
        (cone_generators(mu, torsion, inner), exact),
        (cone_generators(mu, torsion, exact_as_inner(k)), outer),
    ):
        for r in rays:
            assert in_cone(r, mu, torsion, spec, 1e-9)
    # outer faces touch the exact cone: the facet mid-directions lie on it
    phi = math.pi / k
    touch = np.array([mu * math.cos(phi), mu * math.sin(phi), 1.0])
    if torsion is not None:
        touch = np.append(touch, 0.0)
    assert in_cone(touch, mu, torsion, outer, 1e-9)
    # generators span the facet description: every generator satisfies every facet row
    for spec in (inner, outer):
        rows = cone_rows(mu, torsion, spec)[0].D
        assert np.all(rows @ cone_generators(mu, torsion, spec).T >= -1e-9)


def exact_as_inner(k):
    return ConeSpec("pyramid", k, "inner")


@settings(max_examples=50)
@given(seeds)
def test_dual_cone_membership_matches_its_definition(seed):
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.1, 1.5)
    torsion = None if seed % 2 else rng.uniform(0.005, 0.05)
    size = 3 if torsion is None else 4
    spec = [ConeSpec(), ConeSpec("pyramid", 5, "inner"), ConeSpec("pyramid", 5, "outer")][seed % 3]
    # points of the cone: random points of its exact or generator description
    if spec.type == "pyramid":
        rays = cone_generators(mu, torsion, spec)
        samples = rng.exponential(size=(400, len(rays))) ** 3 @ rays
    else:
        fn = rng.exponential(size=400)
        r = np.sqrt(rng.uniform(size=400))
        ang = rng.uniform(0, 2 * math.pi, 400)
        if torsion is None:
            samples = np.column_stack([mu * fn * r * np.cos(ang), mu * fn * r * np.sin(ang), fn])
        else:  # a point of the unit ball in (ft1/mu, ft2/mu, m/gamma), times fn
            u = rng.normal(size=(400, 3))
            u *= (rng.uniform(size=(400, 1)) ** (1 / 3)) / np.linalg.norm(u, axis=1, keepdims=True)
            samples = np.column_stack(
                [mu * fn * u[:, 0], mu * fn * u[:, 1], fn, torsion * fn * u[:, 2]]
            )
    for x in samples[:50]:
        assert in_cone(x, mu, torsion, spec, 1e-9)
    samples = np.array(samples)
    for _ in range(30):
        g = rng.normal(size=size)
        if in_dual_cone(g, mu, torsion, spec, 1e-12):
            assert np.all(samples @ g >= -1e-9)


@settings(max_examples=30)
@given(seeds)
def test_layout_aggregates_match_the_grasp_map(seed):
    problem = random_problem(seed, kinds=("point", "soft_finger", "surface"))
    layout = Layout(problem)
    x = np.random.default_rng(seed).normal(size=layout.nx)
    agg = layout.aggregate(x)
    o = problem.reference_point
    wrench = np.zeros(6)
    for c, f, m in zip(problem.contacts, agg.forces, agg.moments, strict=True):
        wrench[:3] += f
        wrench[3:] += np.cross(c.position - o, f) + m
    assert np.allclose(layout.G @ x, wrench, atol=1e-10)


def test_contact_frame_equals_the_numpy_cross_products_bit_for_bit():
    """``contact_frame`` forms its cross products on floats: the same numbers as numpy's."""
    from forcedist.contacts import _cross, contact_frame

    rng = np.random.default_rng(5)
    for _ in range(2000):
        a = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8, 3)
        b = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8, 3)
        assert np.array_equal(_cross(a, b), np.cross(a, b))
        n = a / np.linalg.norm(a)
        ex = np.array([1.0, 0.0, 0.0])
        guess = ex if np.linalg.norm(np.cross(ex, n)) > 1e-6 else np.array([0.0, 1.0, 0.0])
        t1 = guess - np.dot(guess, n) * n
        t1 /= np.linalg.norm(t1)
        R = contact_frame(n)
        assert np.array_equal(R, np.column_stack([t1, np.cross(n, t1), n]))
        assert R.flags.c_contiguous
