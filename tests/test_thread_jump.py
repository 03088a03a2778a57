"""A pivot's jump along a valley flat along the helix, and an axis whose sense flips
(docs/design.md §33, *A jump.*, *A kink.*, *The axis's sense.*).

Bolt-segment starts in the thread (``test_thread._inner_start``, seed 16) whose crest
edges lie along the nut's flanks: the rolled pivots' valleys are nanometres deep over
fractions of a millimetre, and where the load's moment about the rolled axis changes sign
a pivot jumps along its valley.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_thread import HALF_GEO, MASS, MU, PUSH

from forcedist.thread import rolling
from forcedist.thread.analysis import analyse_start
from forcedist.thread.rolling import DEPTH_TOL, Rolling
from forcedist.thread.states import Start, load_lever, load_of
from forcedist.thread.sweep import is_good, searcher_for
from forcedist.thread.valleys import DISTINCT

POINT_JUMP = Start(
    roll=0.0012036743020182622,
    pitch=0.0009109364853133935,
    yaw=0.4808030314983007,
    offset=(2.9679462068956585e-07, -2.0060066810316832e-07),
    depth=0.00490434613678621,
)
"""The third start of seed 16: step 3 turns about two crest-edge contacts one pitch apart,
and the lower one jumps 0.95 mm along its valley, to a place 4 nm from touching."""

AXIS_FLIP = Start(
    roll=-0.001050626790692916,
    pitch=0.00031979839655929955,
    yaw=6.0046497878992,
    offset=(-6.903372103105308e-07, -2.495716340482348e-06),
    depth=0.003805412277856422,
)
"""The first start of seed 16: a turn about a line contact's chord (a valley flat within
``δ`` over 10 mm of helix) whose chord turns by about 90° within one increment."""

TOL = DEPTH_TOL * HALF_GEO.pitch


@pytest.fixture(scope="module")
def half():
    return searcher_for(HALF_GEO, 0.5)


@pytest.fixture(scope="module")
def point_jump(half):
    return analyse_start(half, POINT_JUMP, MU, MASS, PUSH)


def _clean(searcher, a, open_ok: int) -> None:
    """No contact deeper than ``DEPTH_TOL · P`` into either solid, the last ``open_ok``
    within ``δ`` open (a jump's place, a line's ends), the rest touching within the same
    tolerance; no test point and no span between contacts overlapping.
    """
    geo = searcher.geo
    for k, c in enumerate(a.contacts):
        gap = float(geo.nut_gap(c.point))
        assert -TOL <= gap <= (DISTINCT if k >= len(a.contacts) - open_ok else TOL)
        assert abs(float(geo.bolt_gap(a.pose.inverse(c.point)))) <= TOL
    assert searcher.min_gap(a.pose, [])[0] >= -TOL
    assert searcher.span_min(a.pose, [a.pose.inverse(c.point) for c in a.contacts])[0] >= -TOL


def test_a_jump_to_a_place_within_delta_is_three_point(half, point_jump):
    """Before: the close on the jumping pivot's two places tilted the other pivot's flat
    valley 3.2 nm into the nut, and the search stopped before the jump as quasi-stable with
    a lever of 0.6 (no equilibrium about its axis).  Now the state is the pose before the
    jump, the new place within ``δ`` of touching: three contacts.  The load's moment turns
    over between the chords to the jump's two places (positive about one, negative about
    the other), which is what traps the turn.
    """
    a = point_jump
    assert a.state == "stable_three_point" and a.failure == ""
    assert [c.kind for c in a.contacts] == ["edge", "line", "line"]
    _clean(half, a, open_ok=1)
    assert float(HALF_GEO.nut_gap(a.contacts[2].point)) > TOL  # open by nanometres
    other, old, new = (c.point for c in a.contacts)
    assert np.linalg.norm(new - old) > 0.5e-3  # the jump: half a millimetre and more
    com, F = a.pose.apply(HALF_GEO.mass_centre), load_of(MASS, PUSH)

    def lever(q: np.ndarray) -> float:
        u = (q - other) / np.linalg.norm(q - other)
        return load_lever(com, other, u, F, float(np.linalg.norm(q - other)))

    assert lever(old) > 1e-2 and lever(new) < -1e-2  # (each chord from the other pivot)
    # the force view decides: the three lie within 10° of arc on one side of the bolt, so
    # the cones cannot hold a load along the axis, and the disagreement is reported
    arcs = [math.degrees(math.atan2(c.point[1], c.point[0])) for c in a.contacts]
    assert max(arcs) - min(arcs) < 10.0
    assert not a.force.held and not a.agree and "cannot hold" in a.note


def test_a_jump_to_a_place_beyond_delta_is_a_kink(half, monkeypatch):
    """With ``δ`` shrunk below the new place's 4 nm the same jump is rejected: the stop
    stands before it, quasi-stable (a kink minimum of the centre of mass's height) with the
    lever still large, the note says why, and the design view does not count it.
    """
    monkeypatch.setattr(rolling, "DISTINCT", 1e-12)
    a = analyse_start(half, POINT_JUMP, MU, MASS, PUSH)
    assert a.state == "quasi_stable_two_point"
    assert a.note.startswith("the load's moment about the contact axis changes sign here")
    assert not a.agree and not is_good(a)
    p1, p2 = (c.point for c in a.contacts)
    assert a.force.axis_moment / (MASS * 9.81 + PUSH) / float(np.linalg.norm(p2 - p1)) > 1e-2


def test_an_axis_whose_sense_flips_restarts_the_turn(half, monkeypatch):
    """Review: the chord of a 10 mm line valley turned by about 90° within one increment;
    the sense kept from the increment's start was then arbitrary, and the lever's sign
    flipped (+0.166 to -0.166) with the load's moment unchanged.  That was read as a jump
    and ended three-point on the line.  Now the turn ends ``"axis"`` there and the search
    goes on about the pivots with an axis oriented by the load; it ends three-point with
    every contact clean.
    """
    ends: list[str] = []
    roll = Rolling.roll_until_contact

    def spy(self, *args, **kwargs):
        turn = roll(self, *args, **kwargs)
        ends.append(turn.end)
        return turn

    monkeypatch.setattr(Rolling, "roll_until_contact", spy)
    a = analyse_start(half, AXIS_FLIP, MU, MASS, PUSH)
    assert "axis" in ends and "jump" not in ends
    assert a.state == "stable_three_point" and a.failure == ""
    _clean(half, a, open_ok=2)
    assert a.merges >= 1  # the restart counts toward MAX_MERGES


def test_spans_are_sampled_exactly_and_along_the_helix(half, point_jump):
    """``span_min`` against a dense sampling of the same spans: within 0.1 nm of its least
    gap, and at the jump's state that least gap is no overlap beyond ``DEPTH_TOL · P``.
    ``span_params`` joins two points of one helix 0.6 turns apart the long way round:
    along the helix, ``z - (dz/dθ) θ`` constant.
    """
    a = point_jump
    pts = [a.pose.inverse(c.point) for c in a.contacts]
    g, q = half.span_min(a.pose, pts)
    th, z = half.span_params(pts)
    t = np.linspace(0.0, 1.0, 64 * 32 + 1)
    dense = half.surface_gap(
        a.pose,
        th[:, :1] + t * (th[:, -1:] - th[:, :1]),
        z[:, :1] + t * (z[:, -1:] - z[:, :1]),
    )
    least = float(np.min(dense))
    assert least >= -TOL and g - least <= 1e-10
    assert float(half.surface_gap(a.pose, q[0], q[1])) == pytest.approx(g, abs=1e-15)
    slope = HALF_GEO.lead / (2 * math.pi)
    x0 = HALF_GEO.bolt_point(0.3, 0.6e-3)
    x1 = HALF_GEO.bolt_point(0.3 + 1.2 * math.pi, 0.6e-3 + slope * 1.2 * math.pi)
    th, z = half.span_params([x0, x1])
    assert th[0, -1] - th[0, 0] == pytest.approx(1.2 * math.pi)
    assert np.allclose(z - slope * th, z[0, 0] - slope * th[0, 0], atol=1e-15)
