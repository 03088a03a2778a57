"""Hypothesis strategies: valid problems of every family, and corrupted inputs.

Valid distribution problems (:func:`distribution_cases`) come in several shapes —
legged stances, grasps (contacts on a sphere, normals inwards), walls (mixed normals) —
with point, soft-finger and surface contacts, bounds, linear force constraints, exact and
pyramid cones and every objective; and near-degenerate ones on purpose: ``mu = 0``,
colinear or coincident contacts, loads exactly on the feasibility boundary (centre of
mass above a support edge, gravity on a cone's boundary), normals of extreme magnitude,
and extreme scales (loads 1e-3…1e6 N, lengths 1e-3…1e3 m, through :func:`scale_problem`).

Robot stances perturb ``problems/robot_*.toml``; fixture and rolling problems perturb the
shipped ``fixture_*``/``rolling_*`` files.  Corrupting strategies (:func:`corrupt_calls`)
return a zero-argument callable that must raise an :class:`forcedist.InputError` subclass.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import strategies as st

import forcedist as fd

ROOT = Path(__file__).resolve().parent.parent

DEGENERATE_STANCES: dict[str, Any] = {
    "kind": st.sampled_from(["ring", "two", "colinear", "apex"]),
    "mu": st.sampled_from([1e-3, 0.05, 0.6, 5.0, 50.0]),
    "load": st.sampled_from([1e-3, 1.0, 1e6]),
    "length": st.sampled_from([1e-3, 1.0, 1e3]),
    "seed": st.integers(0, 1000),
}
"""``@given(**DEGENERATE_STANCES)``: the point stances of ``test_dual_newton._stance`` (a
ring, two contacts of rank 5, colinear contacts, an unloaded apex contact) over ``mu``
1e-3..50, loads 1e-3..1e6 and lengths 1e-3..1e3 (through :func:`scale_problem`)."""
PROBLEMS = ROOT / "problems"

DISTRIBUTION_OBJECTIVES = (
    "feasible",
    "min_norm",
    "max_margin",
    "min_friction",
    "max_force_margin",
    "min_peak",
    "track",
)
UNIQUE_OBJECTIVES = ("min_norm", "track", "min_peak", "max_margin", "min_friction")


@dataclass
class Case:
    """One generated problem with the objective to solve and what makes it special."""

    problem: Any
    objective: str
    options: dict[str, Any] = field(default_factory=dict)
    tags: tuple[str, ...] = ()

    def label(self) -> str:
        name = getattr(self.problem, "name", "") or "random"
        return f"{name}[{self.objective}{',' if self.tags else ''}{','.join(self.tags)}]"


# ----- scaling (issue #11 Build 2) ------------------------------------------------------
def scale_contact(c: fd.Contact, b: float, a: float) -> fd.Contact:
    """A contact with lengths × b and forces × a (torsion radius gamma × b)."""
    kw: dict[str, Any] = dict(
        name=c.name,
        normal=c.normal,
        mu=c.mu,
        priority=c.priority,
        weight=c.weight,
        fn_min=c.fn_min * a,
        fn_max=c.fn_max * a,
        tangent=c.tangent,
    )
    if c.type == "surface":
        return fd.SurfaceContact(vertices=np.asarray(c.vertices) * b, **kw)
    if c.type == "soft_finger":
        return fd.SoftFingerContact(position=c.position * b, torsion=c.torsion * b, **kw)
    return type(c)(position=c.position * b, **kw)


def scale_problem(p: fd.DistributionProblem, a: float, b: float) -> fd.DistributionProblem:
    """Loads × a, lengths × b: positions, com, vertices × b; mass, wrench forces and bounds × a;
    moments × a·b; soft-finger torsion radius × b.  Linear rows ``lo <= C F <= hi`` keep C and
    scale their bounds by a (rows in force units).
    """
    body = p.body
    w = np.asarray(body.wrench, float)
    nb = fd.Body(
        mass=body.mass * a,
        com=body.com * b,
        gravity=body.gravity,
        wrench=np.r_[w[:3] * a, w[3:] * a * b],
        point=None if body.point is None else body.point * b,
    )
    cons = tuple(
        fd.LinearForceConstraint(c.C, c.lower * a, c.upper * a, c.labels) for c in p.constraints
    )
    return fd.DistributionProblem(
        tuple(scale_contact(c, b, a) for c in p.contacts),
        nb,
        p.objective,
        p.cone,
        name=p.name,
        constraints=cons,
    )


# ----- building blocks -------------------------------------------------------------------
def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def tilted(tilt: float, az: float) -> np.ndarray:
    return np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])


def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ex = np.array([1.0, 0.0, 0.0])
    g = ex if np.linalg.norm(np.cross(ex, n)) > 1e-3 else np.array([0.0, 1.0, 0.0])
    t1 = unit(g - (g @ n) * n)
    return t1, np.cross(n, t1)


mus = st.one_of(
    st.floats(0.05, 1.2),
    st.floats(0.2, 1.0),
    st.floats(0.3, 0.9),
    st.sampled_from([0.0, 1e-6, 0.3, 0.5, 2.0]),
)
"""Friction coefficients: mostly ordinary, sometimes 0 or 1e-6 (near-degenerate) or large."""
unit_floats = st.floats(0.0, 1.0)


@st.composite
def contact(
    draw,
    name: str,
    p: np.ndarray,
    n: np.ndarray,
    kind: str,
    load: float,
    bounds: bool,
    mu_zero_ok: bool = True,
) -> fd.Contact:
    mu = draw(mus)
    if kind == "soft_finger" and mu <= 0:
        mu = 0.4
    if not mu_zero_ok:
        mu = max(mu, 0.05)
    kw: dict[str, Any] = dict(
        name=name,
        mu=mu,
        priority=draw(st.sampled_from([1.0, 1.0, 0.5, 2.0, 1.5])),
        weight=draw(st.sampled_from([1.0, 1.0, 0.5, 2.0])),
    )
    # the normal's magnitude is free (it is normalised): extreme ones on purpose
    mag = draw(st.sampled_from([1.0, 1.0, 1.0, 1e-100, 3.0, 1e200]))
    kw["normal"] = n * mag
    if bounds:
        kw["fn_min"] = draw(st.sampled_from([0.0, 0.0, 0.01, 0.05])) * load
        kw["fn_max"] = draw(st.sampled_from([math.inf, 0.6, 1.0, 3.0])) * load
    if draw(st.booleans()) and draw(st.booleans()):
        t1, t2 = _frame(n)
        ang = draw(st.floats(0, 2 * math.pi))
        kw["tangent"] = math.cos(ang) * t1 + math.sin(ang) * t2 + 0.3 * n
    if kind == "soft_finger":
        return fd.SoftFingerContact(position=p, torsion=draw(st.floats(0.002, 0.05)), **kw)
    if kind == "surface":
        t1, t2 = _frame(n)
        hx = draw(st.floats(0.01, 0.12))
        hy = draw(st.floats(0.01, 0.12))
        m = draw(st.sampled_from([3, 4, 4, 5]))
        ph = np.linspace(0, 2 * math.pi, m, endpoint=False) + draw(st.floats(0, 1))
        verts = [p + hx * math.cos(a) * t1 + hy * math.sin(a) * t2 for a in ph]
        return fd.SurfaceContact(vertices=np.array(verts), **kw)
    return fd.PointContact(position=p, **kw)


KINDS = st.sampled_from(["point", "point", "point", "soft_finger", "surface"])


@st.composite
def cones(draw) -> fd.ConeSpec:
    if draw(st.integers(0, 3)) == 0:
        return fd.ConeSpec(
            "pyramid",
            draw(st.sampled_from([3, 4, 6, 8])),
            draw(st.sampled_from(["inner", "outer"])),
        )
    return fd.ConeSpec()


@st.composite
def stance(draw) -> tuple[fd.DistributionProblem, tuple[str, ...]]:
    """Feet around the origin, body above; sometimes degenerate on purpose."""
    shape = draw(
        st.sampled_from(["generic"] * 6 + ["colinear", "coincident", "edge", "slope", "single"])
    )
    n = draw(st.integers(3, 6)) if shape not in ("single",) else 1
    radius = draw(st.floats(0.15, 0.6))
    start = draw(st.floats(0, 2 * math.pi))
    jitter = 0.0 if shape == "edge" else 0.4  # edge: even spread, consecutive feet bound the hull
    ang = [start + 2 * math.pi * i / n + draw(st.floats(-jitter, jitter)) for i in range(n)]
    mass = draw(st.floats(2.0, 60.0))
    load = mass * 9.81
    pts = []
    for a in ang:
        z = draw(st.floats(-0.05, 0.05)) if shape == "generic" else 0.0
        pts.append(np.array([radius * math.cos(a), radius * math.sin(a), z]))
    if shape == "colinear":
        pts = [np.array([radius * (2 * i / max(n - 1, 1) - 1), 0.0, 0.0]) for i in range(n)]
    if shape == "coincident":
        pts[1] = pts[0].copy()
    kinds = [draw(KINDS) for _ in range(n)]
    bounds = draw(st.integers(0, 3)) == 0
    contacts = []
    max_tilt = 0.0 if shape in ("edge", "colinear") else draw(st.sampled_from([0.0, 0.2, 0.5]))
    for i, p in enumerate(pts):
        nrm = tilted(draw(st.floats(0, max_tilt)) if max_tilt else 0.0, draw(st.floats(0, 6.3)))
        kind = kinds[i] if shape not in ("coincident",) or i > 1 else "point"
        contacts.append(draw(contact(f"c{i}", p, nrm, kind, load, bounds)))
    com = np.array(
        [
            *(
                np.array(draw(st.lists(st.floats(-1, 1), min_size=2, max_size=2)))
                * radius
                * draw(st.sampled_from([0.2, 0.4, 0.6, 1.3]))
            ),
            draw(st.floats(0.1, 0.9)),
        ]
    )
    wrench = np.zeros(6)
    tags: list[str] = [shape] if shape != "generic" else []
    if shape == "edge":
        com[:2] = 0.5 * (pts[0][:2] + pts[1][:2])
        contacts = [replace_mu(c, max(c.mu, 0.3)) for c in contacts]
        tags.append("boundary")
    elif shape == "slope":  # one foot under the com, gravity on its cone's boundary
        tilt = draw(st.floats(0.05, 0.7))
        nrm = tilted(tilt, draw(st.floats(0, 6.3)))
        p0 = np.array([0.0, 0.0, 0.0])
        contacts = [fd.PointContact(name="c0", position=p0, normal=nrm, mu=math.tan(tilt))]
        com = np.array([0.0, 0.0, 0.5])
        tags.append("boundary")
    elif shape == "single":  # one contact right under the com: G has rank 5 at most
        com[:2] = pts[0][:2]
    elif draw(st.booleans()):
        wrench[:3] = np.array(draw(st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3))) * load
        wrench[3:] = (
            np.array(draw(st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3))) * load * radius
        )
    body = fd.Body(mass=mass, com=com, wrench=wrench)
    cons: tuple = ()
    if draw(st.integers(0, 5)) == 0 and shape not in ("slope",):
        nc = len(contacts)
        C = np.zeros((2, 3 * nc))
        C[0, 0] = 1.0  # x force of the first contact
        C[1, 3 * (nc - 1) : 3 * nc] = [0.3, 0.4, 1.0]  # a mixed row of the last one
        lo = draw(st.floats(-0.3, 0.05))
        hi = lo + draw(st.floats(0.01, 0.5))
        up = draw(st.sampled_from([math.inf, 1.0, 2.0]))
        cons = (fd.LinearForceConstraint(C, [lo * load, -math.inf], [hi * load, up * load]),)
        tags.append("linear")
    prob = fd.DistributionProblem(
        tuple(contacts), body, cone=draw(cones()), name="stance", constraints=cons
    )
    return prob, tuple(tags)


def replace_mu(c: fd.Contact, mu: float) -> fd.Contact:
    return (
        replace(c, mu=mu)
        if c.type != "surface"
        else fd.SurfaceContact(
            name=c.name,
            vertices=c.vertices,
            normal=c.normal,
            mu=mu,
            priority=c.priority,
            weight=c.weight,
            fn_min=c.fn_min,
            fn_max=c.fn_max,
            tangent=c.tangent,
        )
    )


@st.composite
def grasp(draw) -> tuple[fd.DistributionProblem, tuple[str, ...]]:
    """Fingers on a sphere, normals inwards, force limits; an object of 0.1–2 kg."""
    n = draw(st.sampled_from([3, 4, 5, 3, 2]))
    r = draw(st.floats(0.02, 0.1))
    contacts = []
    mass = draw(st.floats(0.1, 2.0))
    load = mass * 9.81
    kind = draw(st.sampled_from(["point", "soft_finger", "soft_finger"]))
    for i in range(n):
        az = 2 * math.pi * i / n + draw(st.floats(-0.3, 0.3))
        el = draw(st.floats(-0.3, 0.3))
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        c = draw(contact(f"f{i}", r * d, -d, kind, load, True, mu_zero_ok=False))
        contacts.append(c)
    wrench = np.r_[
        np.array(draw(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))) * load,
        np.array(draw(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3))) * load * r,
    ]
    body = fd.Body(mass=mass, com=np.zeros(3), wrench=wrench)
    return fd.DistributionProblem(tuple(contacts), body, cone=draw(cones()), name="grasp"), ()


@st.composite
def wall(draw) -> tuple[fd.DistributionProblem, tuple[str, ...]]:
    """A body between a floor and a wall (and sometimes a second wall): mixed normals."""
    mass = draw(st.floats(1.0, 30.0))
    load = mass * 9.81
    contacts = [
        draw(
            contact(
                "floor0",
                np.array([0.2, 0.15, 0.0]),
                np.array([0, 0, 1.0]),
                draw(KINDS),
                load,
                False,
            )
        ),
        draw(
            contact(
                "floor1", np.array([0.2, -0.15, 0.0]), np.array([0, 0, 1.0]), "point", load, False
            )
        ),
        draw(
            contact(
                "wall0", np.array([0.0, 0.0, 0.3]), np.array([1.0, 0, 0]), draw(KINDS), load, False
            )
        ),
    ]
    if draw(st.booleans()):
        contacts.append(
            draw(
                contact(
                    "wall1", np.array([0.0, 0.1, 0.6]), unit([1.0, 0, 0.2]), "point", load, False
                )
            )
        )
    com = np.array(
        [draw(st.floats(0.05, 0.2)), draw(st.floats(-0.1, 0.1)), draw(st.floats(0.1, 0.8))]
    )
    wrench = np.r_[
        np.array([-draw(st.floats(0, 0.4)), draw(st.floats(-0.1, 0.1)), 0.0]) * load, np.zeros(3)
    ]
    body = fd.Body(
        mass=mass,
        com=com,
        wrench=wrench,
        point=draw(st.sampled_from([None, np.array([0.1, 0.0, 0.0])])),
    )
    return fd.DistributionProblem(tuple(contacts), body, cone=draw(cones()), name="wall"), ()


SCALES = st.sampled_from(
    [(1.0, 1.0)] * 6
    + [(1e-3, 1.0), (1e6, 1.0), (1.0, 1e-3), (1.0, 1e3), (1e-3, 1e-3), (1e6, 1e3), (1e3, 1e-2)]
)


@st.composite
def distribution_cases(draw, objectives: tuple[str, ...] = DISTRIBUTION_OBJECTIVES) -> Case:
    """A valid distribution problem, scaled, with one objective (track: with a reference)."""
    prob, tags = draw(st.one_of(stance(), stance(), grasp(), wall()))
    a, b = draw(SCALES)
    if (a, b) != (1.0, 1.0):
        prob = scale_problem(prob, a, b)
        tags = (*tags, f"scale{a:g}x{b:g}")
    obj = draw(st.sampled_from(objectives))
    options: dict[str, Any] = {}
    if obj == "track":
        load = max(float(np.linalg.norm(prob.wrench[:3])), 1e-300)
        ref = (
            np.array(
                draw(
                    st.lists(
                        st.floats(-0.5, 0.5),
                        min_size=3 * len(prob.contacts),
                        max_size=3 * len(prob.contacts),
                    )
                )
            ).reshape(-1, 3)
            * load
        )
        options["reference"] = ref
    return Case(prob.with_objective(obj), obj, options, tuple(tags))


# ----- robots ---------------------------------------------------------------------------
ROBOT_FILES = sorted(PROBLEMS.glob("robot_*.toml"))


@st.composite
def robot_cases(draw, objectives=(*DISTRIBUTION_OBJECTIVES, "min_torque")) -> Case:
    """A shipped robot stance with its joint angles and terrain friction perturbed."""
    from forcedist.io import problem_from_table

    path = draw(st.sampled_from(ROBOT_FILES))
    table = tomllib.loads(path.read_text())
    q = list(table["robot"]["q"])
    for j in range(7, len(q)):
        q[j] = q[j] + draw(st.floats(-0.05, 0.05))
    table["robot"]["q"] = q
    terrain = dict(table["robot"].get("terrain", {}))
    terrain["mu"] = draw(st.sampled_from([0.5, 0.0, 0.3, 0.8, 1.0]))
    table["robot"]["terrain"] = terrain
    obj = draw(st.sampled_from(objectives))
    table["objective"] = {"name": obj}
    if obj == "track":
        table["objective"] = {"name": "min_norm"}
    try:
        prob = problem_from_table(table, PROBLEMS, str(path))
    except fd.InputError:  # a perturbed foot left its terrain plane: the shipped angles
        table["robot"]["q"] = tomllib.loads(path.read_text())["robot"]["q"]
        prob = problem_from_table(table, PROBLEMS, str(path))
    options: dict[str, Any] = {}
    if obj == "track":
        load = float(np.linalg.norm(prob.wrench[:3]))
        options["reference"] = np.tile(
            [0.0, 0.0, load / len(prob.contacts)], (len(prob.contacts), 1)
        )
        prob = prob.with_objective("track", **options)
    return Case(prob, obj, options, (f"robot:{path.stem}",))


# ----- fixture and rolling ---------------------------------------------------------------
def _table(path: Path) -> dict:
    return tomllib.loads(path.read_text())


@st.composite
def fixture_cases(draw) -> Case:
    """A shipped fixture with loads, friction and clamp forces perturbed."""
    from forcedist.io import problem_from_table

    path = draw(st.sampled_from(sorted(PROBLEMS.glob("fixture_*.toml"))))
    t = _table(path)
    f_load = draw(st.sampled_from([0.2, 1.0, 2.0, 5.0]))
    for load in t.get("loads", []):
        load["force"] = [x * f_load for x in load.get("force", [0, 0, 0])]
    for c in t["contacts"]:
        c["mu"] = c["mu"] * draw(st.sampled_from([0.0, 0.5, 1.0, 1.5]))
        if "clamp_force" in c:
            c["clamp_force"] = c["clamp_force"] * draw(st.sampled_from([0.3, 1.0, 2.0]))
    return Case(problem_from_table(t, PROBLEMS, str(path)), "fixture", {}, (path.stem,))


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = unit(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@st.composite
def rolling_cases(draw) -> Case:
    """A shipped rolling scene with friction and spin perturbed, rotated about gravity
    (``options["base"]``: the same scene unrotated).
    """
    import copy

    from forcedist.io import problem_from_table

    path = draw(st.sampled_from(sorted(PROBLEMS.glob("rolling_*.toml"))))
    t = _table(path)
    body = t["body"]
    if isinstance(body.get("spin"), (int, float)):
        body["spin"] = body["spin"] * draw(st.sampled_from([1.0, -1.0, 0.5, 2.0]))
    for s in t["surfaces"]:
        s["mu"] = draw(st.sampled_from([0.0, 0.1, 0.3, 0.6, 1.0]))
    base = problem_from_table(copy.deepcopy(t), PROBLEMS, str(path))
    g = np.asarray(body.get("gravity", [0.0, 0.0, -9.81]), float)
    Rz = _rotation(g, draw(st.floats(0, 2 * math.pi)))
    for key in ("center", "com_offset", "spin"):
        if isinstance(body.get(key), list):
            body[key] = list(Rz @ np.asarray(body[key], float))
    for s in t["surfaces"]:
        s["point"] = list(Rz @ np.asarray(s["point"], float))
        s["normal"] = list(Rz @ np.asarray(s["normal"], float))
    return Case(problem_from_table(t, PROBLEMS, str(path)), "rolling", {"base": base}, (path.stem,))


# ----- corruptions ------------------------------------------------------------------------
BAD_NUMBERS = [
    "0.5",
    "abc",
    True,
    False,
    None,
    {"x": 1},
    [1.0],
    1j,
    math.nan,
    math.inf,
    -math.inf,
    object(),
    b"1",
]
BAD_VECTORS = [
    "0,0,1",
    [True, False, False],
    ["0", "0", "1"],
    [0, 0],
    [0, 0, 1, 0],
    [[0, 0, 1]],
    [math.nan, 0, 1],
    [0, math.inf, 1],
    None,
    5,
    {"x": 1},
    [None, 0, 1],
    [1j, 0, 0],
    np.zeros((3, 3)),
    [[1, 2], [3]],
]
BAD_NAMES = [None, 5, {"x": 1}, ["a"], "", True]


def _base_contact_kwargs() -> dict[str, Any]:
    return dict(name="c", position=[0.1, 0.0, 0.0], normal=[0.0, 0.0, 1.0], mu=0.5)


@st.composite
def corrupt_calls(draw) -> tuple[str, Callable[[], Any]]:
    """A (description, call) whose call must raise an InputError subclass."""
    base_p = fd.PointContact(**_base_contact_kwargs())
    good = fd.DistributionProblem(
        (
            base_p,
            fd.PointContact(name="d", position=[-0.1, 0.1, 0], normal=[0, 0, 1], mu=0.5),
            fd.PointContact(name="e", position=[-0.1, -0.1, 0], normal=[0, 0, 1], mu=0.5),
        ),
        fd.Body(mass=1.0, com=[0, 0, 0.3]),
    )
    which = draw(
        st.sampled_from(
            [
                "point",
                "soft",
                "surface",
                "body",
                "problem",
                "solve",
                "objective",
                "linear",
                "cone",
                "rolling",
                "fixture",
            ]
        )
    )
    if which == "point":
        key = draw(
            st.sampled_from(
                [
                    "position",
                    "normal",
                    "tangent",
                    "mu",
                    "priority",
                    "weight",
                    "fn_min",
                    "fn_max",
                    "name",
                ]
            )
        )
        pool = (
            BAD_VECTORS
            if key in ("position", "normal", "tangent")
            else BAD_NAMES
            if key == "name"
            else BAD_NUMBERS
        )
        bad = draw(st.sampled_from([b for b in pool if not (key == "tangent" and b is None)]))
        if key in ("fn_max",) and bad == math.inf:
            bad = -math.inf
        kw = {**_base_contact_kwargs(), key: bad}
        return f"PointContact({key}={bad!r})", lambda: fd.PointContact(**kw)
    if which == "soft":
        key = draw(st.sampled_from(["torsion", "mu"]))
        bad = draw(
            st.sampled_from([*BAD_NUMBERS, 0.0, -1.0] if key == "torsion" else [*BAD_NUMBERS, 0.0])
        )
        kw = {**_base_contact_kwargs(), "torsion": 0.01, key: bad}
        return f"SoftFingerContact({key}={bad!r})", lambda: fd.SoftFingerContact(**kw)
    if which == "surface":
        bad = draw(
            st.sampled_from(
                [
                    [[0, 0, 0], [1, 0, 0]],
                    [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
                    [[0, 0, 0], [1, 0, 0], [0, 1, 0.5]],
                    [[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]],
                    "abc",
                    None,
                    [[0, 0, 0], [1, 0, math.nan], [0, 1, 0]],
                    [["0", 0, 0], [1, 0, 0], [0, 1, 0]],
                    [[True, 0, 0], [1, 0, 0], [0, 1, 0]],
                    5,
                ]
            )
        )
        return (
            f"SurfaceContact(vertices={bad!r})",
            lambda: fd.SurfaceContact(name="s", vertices=bad, normal=[0, 0, 1], mu=0.5),
        )
    if which == "body":
        key = draw(st.sampled_from(["mass", "com", "gravity", "wrench", "point"]))
        pool = BAD_NUMBERS if key == "mass" else [*BAD_VECTORS, [0] * 5, [math.nan] * 6]
        bad = draw(st.sampled_from([*pool, -1.0] if key == "mass" else pool))
        if key != "wrench" and isinstance(bad, list) and len(bad) in (5, 6) and key != "mass":
            bad = [0, 0]
        if key == "point" and bad is None:
            bad = "origin"
        base = {"mass": 1.0}
        return f"Body({key}={bad!r})", lambda: fd.Body(**{**base, key: bad})
    if which == "problem":
        bad = draw(
            st.sampled_from([None, 5, "abc", (), (None,), (base_p, base_p), [5], ({"name": "c"},)])
        )
        return f"DistributionProblem(contacts={bad!r})", lambda: fd.DistributionProblem(bad)
    if which == "objective":
        choice = draw(st.integers(0, 3))
        if choice == 0:
            bad = draw(st.sampled_from([5, None, "nope", ["min_norm"], {"x": 1}]))
            return f"ObjectiveSpec({bad!r})", lambda: fd.ObjectiveSpec(bad)
        if choice == 1:
            bad = draw(st.sampled_from([5, "abc", [1, 2], None]))
            return (
                f"ObjectiveSpec(options={bad!r})",
                lambda: fd.solve(good, objective=fd.ObjectiveSpec("min_norm", bad)),
            )
        if choice == 2:
            opt = draw(
                st.sampled_from(
                    [
                        ("max_margin", "algorithm", "nope"),
                        ("max_margin", "priority_mode", 5),
                        ("max_margin", "tol", "1e-9"),
                        ("max_margin", "step", -1.0),
                        ("min_friction", "tol", math.nan),
                        ("track", "reference", [[0, 0, 1]]),
                        ("track", "reference", "abc"),
                        ("track", "reference", [[math.nan, 0, 0]] * 3),
                        ("min_norm", "bogus", 1),
                    ]
                )
            )
            return (
                f"solve({opt[0]}, {opt[1]}={opt[2]!r})",
                lambda: fd.solve(good, objective=opt[0], **{opt[1]: opt[2]}),
            )
        bad = draw(st.sampled_from([5, ["min_norm"], "nope", b"min_norm", {"x": 1}]))
        return f"solve(objective={bad!r})", lambda: fd.solve(good, objective=bad)
    if which == "solve":
        key, bad = draw(
            st.sampled_from(
                [
                    ("cone", 5),
                    ("cone", "round"),
                    ("cone", ["exact"]),
                    ("solver", 5),
                    ("solver", "nope"),
                    ("solver", ["clarabel"]),
                    ("problem", None),
                    ("problem", 5),
                    ("problem", "p.toml"),
                ]
            )
        )
        if key == "problem":
            return f"solve({bad!r})", lambda: fd.solve(bad)
        return f"solve({key}={bad!r})", lambda: fd.solve(good, **{key: bad})
    if which == "linear":
        bad = draw(
            st.sampled_from(
                [
                    dict(C=np.ones((1, 9)), lower=[math.nan], upper=[1.0]),
                    dict(C=np.ones((1, 9)), lower=[0.0], upper=[math.nan]),
                    dict(C=np.ones((1, 9)), lower=["0"], upper=[1.0]),
                    dict(C=np.ones((1, 9)), lower=[2.0], upper=[1.0]),
                    dict(C=np.ones((1, 9)), lower=[0.0, 0.0], upper=[1.0]),
                    dict(C=[[math.nan] * 9], lower=[0.0], upper=[1.0]),
                    dict(C="abc", lower=[0.0], upper=[1.0]),
                    dict(C=np.ones((1, 9)), lower=[True], upper=[1.0]),
                    dict(C=np.ones((1, 4)), lower=[0.0], upper=[1.0]),
                    dict(C=None, lower=[0.0], upper=[1.0]),
                ]
            )
        )

        def call(bad=bad):
            con = fd.LinearForceConstraint(**bad)
            return fd.solve(good.replace(constraints=(con,)))

        return f"LinearForceConstraint({bad!r})", call
    if which == "cone":
        bad = draw(
            st.sampled_from(
                [
                    dict(type="round"),
                    dict(type=5),
                    dict(facets=2),
                    dict(facets=4.0),
                    dict(facets="4"),
                    dict(facets=True),
                    dict(approximation="mid"),
                    dict(approximation=None),
                ]
            )
        )
        return f"ConeSpec({bad!r})", lambda: fd.ConeSpec(**bad)
    if which == "rolling":
        from forcedist.rolling.model import RollingProblem, Sphere, SupportPlane

        key, bad = draw(
            st.sampled_from(
                [
                    ("mu", "0.5"),
                    ("mu", -1.0),
                    ("mu", math.nan),
                    ("mu", True),
                    ("normal", [0, 0, 0]),
                    ("normal", "z"),
                    ("point", [math.inf, 0, 0]),
                    ("radius", -1.0),
                    ("radius", "1"),
                    ("mass", math.nan),
                    ("mass", None),
                    ("center", [0, 0]),
                    ("spin", "fast"),
                    ("problem", None),
                ]
            )
        )
        plane_kw = dict(name="A", point=[0, 0, -0.1], normal=[0, 0, 1], mu=0.3)
        plane2 = SupportPlane(name="B", point=[0.1, 0, 0], normal=[-1, 0, 0], mu=0.3)
        sph_kw = dict(radius=0.1, mass=1.0, center=[0, 0, 0], spin=1.0)

        def call():
            if key == "problem":
                return RollingProblem(None, (plane2, plane2))
            if key in plane_kw:
                pa = SupportPlane(**{**plane_kw, key: bad})
                return fd.solve(RollingProblem(Sphere(**sph_kw), (pa, plane2)))
            return fd.solve(
                RollingProblem(Sphere(**{**sph_kw, key: bad}), (SupportPlane(**plane_kw), plane2))
            )

        return f"rolling({key}={bad!r})", call
    from forcedist.fixture.model import FixtureContact

    key, bad = draw(
        st.sampled_from(
            [
                ("kn", "1e10"),
                ("kn", -1.0),
                ("kn", math.nan),
                ("kt", True),
                ("role", "holder"),
                ("role", 5),
                ("clamp_force", "5"),
                ("preload", math.inf),
                ("kt_law", "cubic"),
            ]
        )
    )
    kw = {**_base_contact_kwargs(), "kn": 1e9, "kt": 1e6, key: bad}
    return f"FixtureContact({key}={bad!r})", lambda: FixtureContact(**kw)


# ----- file corruptions (TOML tables) ----------------------------------------------------
@st.composite
def corrupt_tables(draw) -> tuple[str, dict]:
    """A distribution problem table with one field corrupted (still valid TOML)."""
    t = tomllib.loads((PROBLEMS / "quadruped_flat.toml").read_text())
    where = draw(st.sampled_from(["kind", "contact", "body", "objective", "cone", "top"]))
    bad_values = [
        "0.6",
        True,
        [True, False, False],
        {"x": 1},
        ["distribution"],
        "nan",
        [],
        [[1, 2, 3]],
        "inf",
    ]
    if where == "kind":
        bad = draw(st.sampled_from([["distribution"], 5, {"x": 1}, "grasp", True]))
        t["kind"] = bad
        return f"kind = {bad!r}", t
    if where == "contact":
        key = draw(
            st.sampled_from(
                [
                    "mu",
                    "position",
                    "normal",
                    "type",
                    "name",
                    "fn_max",
                    "priority",
                    "weight",
                    "torsion",
                    "vertices",
                ]
            )
        )
        bad = draw(st.sampled_from(bad_values))
        if key == "name" and bad in ("0.6", "nan", "inf"):
            bad = {"x": 1}
        t["contacts"][0][key] = bad
        return f"contacts[0].{key} = {bad!r}", t
    if where == "body":
        key = draw(st.sampled_from(["mass", "com", "wrench", "gravity", "point", "bogus"]))
        bad = draw(st.sampled_from(bad_values))
        t["body"][key] = bad
        return f"body.{key} = {bad!r}", t
    if where == "objective":
        bad = draw(
            st.sampled_from(
                [
                    {"name": "nope"},
                    {"name": 5},
                    {"name": "max_margin", "tol": "1"},
                    5,
                    {"name": "min_norm", "extra": 1},
                ]
            )
        )
        t["objective"] = bad
        return f"objective = {bad!r}", t
    if where == "cone":
        bad = draw(
            st.sampled_from(
                [
                    {"type": "round"},
                    {"type": "pyramid", "facets": 2},
                    {"type": "pyramid", "facets": "4"},
                    "exact",
                    {"type": "pyramid", "facets": 4.5},
                ]
            )
        )
        t["cone"] = bad
        return f"cone = {bad!r}", t
    bad = draw(
        st.sampled_from(
            [
                {"name": {"x": 1}},
                {"contacts": []},
                {"contacts": 5},
                {"unknown": 1},
                {"contacts": [5]},
                {"body": 5},
            ]
        )
    )
    t.update(bad)
    return f"top {bad!r}", t
