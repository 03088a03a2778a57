"""The vectorised Jenkins element against a scalar reference (one point, one sample at a time).

The reference below is the element written plainly: a loop over points and samples with
scalar stick/slip/open logic and forward-mode tangents marched sample by sample; the
periodic slider by the same Newton iteration on the period map.  The vectorised element
(time-major sample loop, tangents from the recorded states) must reproduce it to 1e-10.
"""

import math

import numpy as np
from conftest import ci_examples
from hypothesis import given, settings
from hypothesis import strategies as st

from forcedist.damper.friction import OPEN, SLIP, STICK, TIE, PointSet, march
from forcedist.damper.hbm import Harmonics


def _sample(pts, p, uk, w):
    """One sample of point ``p``: (fn, ft, new slider, state, unit trial, |trial|, dn)."""
    dn = pts.gap0[p] - uk[2]
    fn = pts.kn[p] * max(dn, 0.0) if pts.kn[p] > 0 else pts.fixed_normal[p]
    trial = -pts.kt[p] * (uk[:2] - w)
    tn = math.sqrt(trial[0] * trial[0] + trial[1] * trial[1])  # as numpy.linalg.norm
    e = trial / tn if tn > 0 else trial
    if fn <= 0:
        return fn, np.zeros(2), uk[:2].copy(), OPEN, e, tn, dn
    cap = pts.mu[p] * fn
    if tn <= cap * (1 + TIE):
        return fn, trial, w.copy(), STICK, e, tn, dn
    ft = cap * e
    return fn, ft, uk[:2] + ft / pts.kt[p], SLIP, e, tn, dn


def _ref_period(pts, p, u, w, du=None, dw=None):
    """One period of point ``p`` from slider ``w`` with tangents ``dw`` ``(2, K)``."""
    Nt = u.shape[0]
    force, state, slider = np.zeros((Nt, 3)), np.zeros(Nt, dtype=int), np.zeros((Nt, 2))
    margin = np.full(Nt, np.inf)  # |trial| − μ fn of a closed sample, relative
    K = 0 if dw is None else dw.shape[1]
    dforce = np.zeros((Nt, 3, K))
    for k in range(Nt):
        fn, ft, w_new, s, e, tn, dn = _sample(pts, p, u[k], w)
        if dw is not None:
            duk = np.zeros((3, K)) if du is None else du[k]
            dfn = -pts.kn[p] * duk[2] if (pts.kn[p] > 0 and dn > 0) else np.zeros(K)
            dtrial = -pts.kt[p] * (duk[:2] - dw)
            if s == STICK:
                dft = dtrial
            elif s == SLIP:
                proj = (np.eye(2) - np.outer(e, e)) / tn
                dft = pts.mu[p] * (np.outer(e, dfn) + fn * proj @ dtrial)
                dw = duk[:2] + dft / pts.kt[p]
            else:
                dft = np.zeros((2, K))
                dw = duk[:2].copy()
            dforce[k, :2], dforce[k, 2] = dft, dfn
        if fn > 0:
            margin[k] = (tn - pts.mu[p] * fn) / (pts.mu[p] * fn + 1e-300)
        force[k] = [ft[0], ft[1], fn]
        state[k], slider[k] = s, w_new
        w = w_new
    return w, dw, force, state, slider, dforce, margin


def _ref_march(pts, u, basis, tol=1e-10, max_periods=30):
    """The element's algorithm, point by point (:func:`forcedist.damper.friction.march`)."""
    P, Nt, _ = u.shape
    first = [_ref_period(pts, p, u[p], pts.slider0[p].astype(float)) for p in range(P)]
    active = np.array([np.any(f[3] != STICK) for f in first])
    fn_max = np.array([f[2][:, 2].max() for f in first])
    scale = max(np.max(pts.mu * fn_max / pts.kt), np.max(np.abs(u[:, :, :2])), 1e-300)
    w = np.array([first[p][0] if active[p] else pts.slider0[p] for p in range(P)], dtype=float)
    periods, idx = 1, np.flatnonzero(active)
    while idx.size and periods < max_periods:
        maps = [_ref_period(pts, p, u[p], w[p], dw=np.eye(2)) for p in idx]
        periods += 1
        r = np.array([m[0] for m in maps]) - w[idx]
        if np.max(np.abs(r)) <= tol * scale:
            break
        for j, p in enumerate(idx):
            A = np.eye(2) - maps[j][1]
            w[p] = w[p] + (np.linalg.solve(A, r[j]) if abs(np.linalg.det(A)) > 1e-8 else r[j])
    nh = basis.shape[1]
    K = 3 * nh
    du = np.zeros((Nt, 3, K + 2))
    for c in range(3):
        du[:, c, c * nh : (c + 1) * nh] = basis
    out = []
    for p in range(P):
        seed = np.zeros((2, K + 2))
        seed[:, K:] = np.eye(2)
        _, dw, force, state, slider, dforce, margin = _ref_period(pts, p, u[p], w[p], du, seed)
        dwstar = np.zeros((2, K))
        A = np.eye(2) - dw[:, K:]
        if active[p] and abs(np.linalg.det(A)) > 1e-8:
            dwstar = np.linalg.solve(A, dw[:, :K])
        elif active[p]:  # slipped early, then a cycle that only touches the limit
            v = u[p, :, :2] - w[p]
            fn = force[:, 2]
            ks = int(np.argmax(np.hypot(v[:, 0], v[:, 1]) - pts.mu[p] * fn / pts.kt[p]))
            ev = v[ks] / max(math.hypot(*v[ks]), 1e-300)
            duk = du[ks][:, :K]
            closed = pts.kn[p] > 0 and fn[ks] > 0
            dfk = -pts.kn[p] * duk[2] if closed else np.zeros(K)
            dwstar = np.outer(ev, ev @ duk[:2] - pts.mu[p] / pts.kt[p] * dfk)
            if np.all(np.abs(first[p][0] - w[p]) <= 1e-12 * scale):
                start = pts.slider0[p].astype(float)
                dwstar = _ref_period(pts, p, u[p], start, du[:, :, :K], np.zeros((2, K)))[1]
        total = dforce[..., :K] + np.einsum("kij,jn->kin", dforce[..., K:], dwstar)
        out.append((force, state, slider, total.reshape(Nt, 3, 3, nh), margin))
    return out, periods


@settings(max_examples=ci_examples(60, 8))
@given(
    seed=st.integers(0, 2**31 - 1),
    npoints=st.integers(1, 12),
    amp=st.floats(0.05, 3.0),
    open_some=st.booleans(),
)
def test_vectorised_element_equals_the_scalar_reference(seed, npoints, amp, open_some):
    """Stick, 2-D slip, opening and fixed normal loads: forces, states, sliders, Jacobian."""
    rng = np.random.default_rng(seed)
    hm = Harmonics.make(2, 24)
    P = npoints
    elastic = rng.random(P) < 0.7
    pts = PointSet(
        kt=rng.uniform(0.5, 2.0, P),
        kn=np.where(elastic, rng.uniform(0.5, 2.0, P), 0.0),
        mu=rng.uniform(0.1, 0.5, P),
        gap0=rng.uniform(0.3, 2.0, P) if open_some else rng.uniform(5.0, 6.0, P),
        fixed_normal=rng.uniform(0.2, 1.0, P),
        slider0=rng.uniform(-0.3, 0.3, (P, 2)),
    )
    c = rng.normal(size=(P, 3, hm.nh)) * amp
    c[:, 2, 0] = 0.0
    u = np.einsum("kh,pch->pkc", hm.gamma, c)
    m = march(pts, u, hm.gamma)
    ref, periods = _ref_march(pts, u, hm.gamma)
    assert m.periods == periods
    scale = max(1.0, float(np.max(np.abs(m.force))))
    corners = 0
    for p, (force, state, slider, dforce, margin) in enumerate(ref):
        np.testing.assert_array_equal(m.state[p], state)
        np.testing.assert_allclose(m.force[p], force, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(m.slider[p], slider, rtol=0, atol=1e-10 * scale)
        # a sticking cycle that touches the friction limit at two samples is a corner of
        # the period map: the Jacobian is set-valued there (either touch may bind); a cycle
        # that slips somewhere is no corner, however many samples touch the limit
        if np.all(state == STICK) and np.sum(np.abs(margin) <= 1e-9) >= 2:
            corners += 1
            continue
        big = max(1.0, float(np.max(np.abs(dforce))))
        np.testing.assert_allclose(m.dforce[p], dforce, rtol=0, atol=1e-10 * big)
    assert corners <= max(1, P // 4)


def test_the_reference_reaches_every_state():
    """The fuzzed family covers stick, slip and opening (a test of the strategy above)."""
    rng = np.random.default_rng(3)
    hm = Harmonics.make(2, 24)
    P = 8
    pts = PointSet(
        np.ones(P), np.ones(P), np.full(P, 0.3), np.full(P, 0.5), np.ones(P), np.zeros((P, 2))
    )
    c = rng.normal(size=(P, 3, hm.nh))
    c[:, 2, 0] = 0.0
    u = np.einsum("kh,pch->pkc", hm.gamma, c)
    states = set(np.unique(march(pts, u, None).state).tolist())
    assert states == {STICK, SLIP, OPEN}
