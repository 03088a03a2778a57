"""The 2-D Jenkins element of the damper family: the periodic cycle and its tangents.

A 2-D slider dragged along a closed path contracts towards its cycle slowly, so the cycle
is found by Newton's method on the period map; these tests check it against long plain
marching, and the tangents (through the periodic state) against finite differences.
"""

import numpy as np
from conftest import ci_examples
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from forcedist.damper.friction import SLIP, STICK, PointSet, _period, march
from forcedist.damper.hbm import Harmonics

HM = Harmonics.make(2, 32)


def _points(P: int, rng: np.random.Generator, elastic: bool = True) -> PointSet:
    return PointSet(
        kt=rng.uniform(0.5, 2.0, P),
        kn=rng.uniform(0.5, 2.0, P) if elastic else np.zeros(P),
        mu=rng.uniform(0.2, 0.5, P),
        gap0=rng.uniform(1.0, 2.0, P),
        fixed_normal=rng.uniform(0.5, 1.0, P),
        slider0=rng.uniform(-0.3, 0.3, (P, 2)),
    )


def _motion(P: int, rng: np.random.Generator, amp: float) -> np.ndarray:
    """Harmonic coefficients ``(P, 3, 2H+1)``: elliptic tangential paths, a varying normal."""
    c = rng.normal(size=(P, 3, HM.nh)) * amp
    c[:, 2] *= 0.3  # the normal motion stays below the approach (no opening here)
    c[:, :, 0] *= 0.2
    return c


def _u(c: np.ndarray) -> np.ndarray:
    return np.einsum("kh,pch->pkc", HM.gamma, c)


def test_the_cycle_is_the_limit_of_long_marching():
    """A slider dragged over a short arc shakes down slowly; Newton's cycle is the limit."""
    th = 2 * np.pi * np.arange(32) / 32
    one = np.ones(1)
    pts = PointSet(one, np.zeros(1), one, one, one, np.array([[0.0, 0.6]]))  # radius 1
    u = np.zeros((1, 32, 3))
    u[0, :, 0], u[0, :, 1] = 1.02 * np.cos(th), 0.8 * np.sin(th)
    m = march(pts, u, None, max_periods=30)
    assert m.converged and m.periods <= 10 and np.any(m.state == SLIP)
    w = pts.slider0.copy()
    force, state, slider = np.zeros_like(m.force), np.zeros_like(m.state), np.zeros_like(m.slider)
    drift = []
    for _ in range(250):
        w_prev = w
        w = _period(pts, u, w, force, state, slider)
        drift.append(float(np.max(np.abs(w - w_prev))))
    assert drift[29] > 1e-6  # after 30 plain periods the slider still moves
    assert drift[-1] < 1e-13
    np.testing.assert_allclose(m.slider, slider, atol=1e-10)
    np.testing.assert_allclose(m.force, force, atol=1e-10)


def test_a_point_that_never_slips_keeps_the_quasi_static_slider():
    rng = np.random.default_rng(4)
    pts = _points(5, rng)
    u = _u(_motion(5, rng, 1e-3))
    u[:, :, :2] += pts.slider0[:, None, :]
    m = march(pts, u, HM.gamma)
    assert np.all(m.state == STICK)
    np.testing.assert_allclose(m.slider, np.broadcast_to(pts.slider0[:, None], m.slider.shape))


@settings(max_examples=ci_examples(25, 5))
@given(seed=st.integers(0, 2**31 - 1), amp=st.floats(0.05, 2.0), elastic=st.booleans())
@example(seed=228, amp=0.1313729533153445, elastic=False)
@example(seed=1321, amp=0.848781694062829, elastic=True)
def test_cycle_tangents_match_finite_differences(seed, amp, elastic):
    """d force / d c through the periodic state, against central differences.

    The two examples each hold a point whose cycle sticks throughout and touches the
    friction limit at two samples (a corner of the discs the slider must stay in,
    docs/design.md §35): its tangent is checked too; forward and backward differences agree
    with it alike (to 4e-7 of the largest entry), so the corner is no kink to skip.
    """
    rng = np.random.default_rng(seed)
    P = 6
    pts = _points(P, rng, elastic)
    c = _motion(P, rng, amp)
    m = march(pts, _u(c), HM.gamma)
    assume(m.converged and np.any(m.state == SLIP))
    assert m.dforce is not None
    eps = 1e-7 * amp
    err, big = 0.0, np.max(np.abs(m.dforce))
    for comp in range(3):
        for h in range(HM.nh):
            dc = np.zeros_like(c)
            dc[:, comp, h] = eps
            mp, mm = march(pts, _u(c + dc), None), march(pts, _u(c - dc), None)
            fd = (mp.force - mm.force) / (2 * eps)
            # a sample switching stick/slip inside ±eps makes a kink: skip those points
            same = np.all(mp.state == m.state, axis=1) & np.all(mm.state == m.state, axis=1)
            if np.any(same):
                err = max(err, float(np.max(np.abs(fd - m.dforce[:, :, :, comp, h])[same])))
    assert err <= 1e-5 * big
