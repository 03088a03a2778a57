"""Property tests of the thread family (docs/design.md §33): hypothesis over ISO pairs and starts.

The geometry properties are cheap and drawn widely; a start's search costs about a second,
so CI draws a few (the same derandomised ones every run) and the slow run draws more.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from conftest import PROBLEMS, ci_examples
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import forcedist as fd
from forcedist.certificate import dual_vectors, verify_certificate
from forcedist.cones import ConeSpec, in_dual_cone
from forcedist.errors import InputError
from forcedist.layout import Layout
from forcedist.thread import forces as fv
from forcedist.thread.analysis import analyse_start
from forcedist.thread.geometry import ThreadGeometry
from forcedist.thread.iso import parse_size
from forcedist.thread.states import STATES, Start, load_of
from forcedist.thread.sweep import searcher_for

MU, MASS, PUSH = 0.3, 0.005, 2.0
SIZES = ("M6", "M8", "M10", "M12", "M8x1", "M10x1.25", "M12x1.5")


@st.composite
def pairs(draw) -> ThreadGeometry:
    """An ISO pair: size, nut position (G, H), bolt position (e, f, g, h), hand, starts."""
    size = parse_size(draw(st.sampled_from(SIZES)))
    geo = ThreadGeometry.iso(
        size,
        draw(st.sampled_from("GH")),
        draw(st.sampled_from("efgh")),
        starts=draw(st.integers(1, 2)),
    )
    return geo.mirrored() if draw(st.booleans()) else geo


@settings(max_examples=ci_examples(400, 60), deadline=None)
@given(
    geo=pairs(),
    theta=st.floats(-math.pi, math.pi),
    r=st.floats(0.0, 1.0),
    w=st.floats(0.0, 1.0),
    phi=st.floats(0.0, 2 * math.pi),
)
def test_the_nut_is_a_helicoid_and_its_mirror_is_the_other_hand(geo, theta, r, w, phi):
    """Inside the thread (a lead or more from the countersink and the bottom) the nut's gap is
    screw-invariant: turning a point by θ about +z and raising it by ``k L θ / 2π`` keeps its
    gap; the mirror ``y -> -y`` of a point has the same gap to the other hand's nut.  The
    points span the flank band (radii from the minor to the major diameter, where the gap is
    the flank's and not the faces') at every depth two leads clear of the ends.
    """
    lo = -geo.height + 2 * geo.lead
    hi = geo.countersink_depth - 2 * geo.lead
    assume(hi > lo)  # (a short nut with two starts has no such depth)
    z = lo + w * (hi - lo)
    rad = geo.size.d1 / 2 + r * (geo.size.d - geo.size.d1) / 2
    p = np.array([rad * math.cos(phi), rad * math.sin(phi), z])
    Q = Rotation.from_rotvec([0.0, 0.0, theta]).as_matrix()
    image = Q @ p + np.array([0.0, 0.0, geo.hand * geo.lead * theta / (2 * math.pi)])
    g = float(geo.nut_gap(p))
    scale = 1e-12 * geo.size.d
    assert float(geo.nut_gap(image)) == pytest.approx(g, abs=scale)
    M = np.diag([1.0, -1.0, 1.0])
    assert float(geo.mirrored().nut_gap(M @ p)) == pytest.approx(g, abs=scale)


@settings(max_examples=ci_examples(200, 40), deadline=None)
@given(geo=pairs(), frac=st.floats(0.0, 0.999))
def test_a_nut_with_less_than_a_lead_of_thread_is_refused(geo, frac):
    """Every pair refuses a nut whose thread below the countersink is shorter than one lead,
    naming ``nut.height``, and accepts one just longer.
    """
    from dataclasses import replace

    base = -geo.countersink_depth
    with pytest.raises(InputError) as err:
        replace(geo, height=base + frac * geo.lead)
    assert err.value.field in ("nut.height", "nut.countersink")
    assert replace(geo, height=base + 1.001 * geo.lead).height > base


@functools.cache
def _searcher():
    geo = fd.load_problem(PROBLEMS / "thread_m8_three_point.toml").geometry
    return searcher_for(geo, 0.5)


@settings(
    max_examples=ci_examples(25, 3),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    roll=st.floats(-8.0, 8.0),
    pitch=st.floats(-8.0, 8.0),
    yaw=st.floats(0.0, 360.0),
    ox=st.floats(-2e-4, 2e-4),
    oy=st.floats(-2e-4, 2e-4),
)
@example(roll=1.0, pitch=0.0, yaw=180.0, ox=0.0, oy=0.0)  # held three-point (the shipped file)
def test_random_starts_reach_a_checked_state(roll, pitch, yaw, ox, oy):
    """A random M8 start from above (tilt up to 8° about either axis, any yaw, offset up to
    0.2 mm), with the default rolling search, to its final state and to the state after
    step 2: a known state, every contact within ``1e-6 P`` of both surfaces, and a force view
    that stands.  A held three-point state has a positive margin and a distribution that
    passes the gate and balances the load; an unstable two-point state (every history passes
    one: ``stop="two_point"``) has a load moment about its axis, and the pivot twist is a
    verified certificate (``G_iᵀ y`` in every dual cone, ``y · w > 0``).
    """
    s = _searcher()
    P = s.geo.pitch
    start = Start(math.radians(roll), math.radians(pitch), math.radians(yaw), (ox, oy))
    for stop in ("final", "two_point"):
        a = analyse_start(s, start, MU, MASS, PUSH, stop=stop)
        assert a.state in STATES and a.state != "search_failed", a.note
        for c in a.contacts:
            assert abs(c.depth) <= 1e-6 * P
            assert abs(float(s.geo.nut_gap(c.point))) <= 1e-6 * P
            assert abs(float(s.geo.bolt_gap(a.pose.inverse(c.point)))) <= 1e-6 * P
        view = a.force
        if a.state == "stable_three_point" and view.held:
            assert view.margin is not None and view.margin > 0
            assert view.check is not None and view.check.passed
            total = view.forces.sum(axis=0)
            assert np.allclose(total, -load_of(MASS, PUSH), rtol=1e-6, atol=1e-9)
        if a.state == "unstable_two_point":
            assert view.axis_moment is not None and abs(view.axis_moment) > 0
            assert not view.held
            c1, c2 = a.contacts
            F = load_of(MASS, PUSH)
            com = a.pose.apply(s.geo.mass_centre)
            load = np.concatenate([F, np.cross(com - c1.point, F)])
            stance = fv.stance([c1.point, c2.point], [c1.normal, c2.normal], MU, load, c1.point)
            layout = Layout(stance)
            axis = (c2.point - c1.point) / np.linalg.norm(c2.point - c1.point)
            cert = fv.pivot_certificate(layout, c1.point, axis, float(axis @ load[3:]))
            assert cert is not None and cert.verified and verify_certificate(layout, cert)
            for g in dual_vectors(layout, cert):
                assert in_dual_cone(g, MU, None, ConeSpec(), 1e-9 * np.linalg.norm(cert.y))
            assert float(cert.y @ load) > 0
