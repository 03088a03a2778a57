"""Shared fixtures and random-problem strategies for the test suite."""

from __future__ import annotations

import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import forcedist as fd

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"

os.environ.setdefault("MPLBACKEND", "Agg")

settings.register_profile(
    "default", deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True
)
# CI draws the same examples every run (a landing must not depend on luck); local runs
# explore new ones.  HYPOTHESIS_PROFILE overrides either.
settings.register_profile("ci", parent=settings.get_profile("default"), derandomize=True)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default")
)


def _require_installed() -> None:
    """With ``FORCEDIST_REQUIRE_INSTALLED=1`` (the CI), stop unless forcedist is installed.

    The suite must exercise the installed distribution (site-packages), never the source
    tree beside it; ``python -P -m pytest`` keeps the tree off ``sys.path``.
    """
    if os.environ.get("FORCEDIST_REQUIRE_INSTALLED") != "1":
        return
    where = Path(fd.__file__).resolve()
    if "site-packages" not in where.parts:
        pytest.exit(
            f"forcedist is imported from {where}, not from site-packages: install it "
            "(pip install '.[all,test]') and run python -P -m pytest",
            returncode=3,
        )


@pytest.fixture
def problems_dir() -> Path:
    return PROBLEMS


def tilted_normal(rng: np.random.Generator, max_tilt: float) -> np.ndarray:
    """A unit normal within ``max_tilt`` [rad] of +z."""
    tilt = rng.uniform(0.0, max_tilt)
    az = rng.uniform(0.0, 2 * math.pi)
    return np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])


def random_problem(
    seed: int,
    n: int | None = None,
    *,
    max_tilt: float = 0.5,
    com_spread: float = 0.6,
    kinds: tuple[str, ...] = ("point",),
    bounds: bool = False,
    extra_wrench: bool = True,
    priorities: bool = False,
) -> fd.DistributionProblem:
    """A random legged-stance-like problem (feet around the origin, body above).

    ``com_spread`` scales the horizontal centre-of-mass offset relative to the feet
    radius: small values give feasible stances, values above 1 often infeasible ones.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7)) if n is None else n
    radius = rng.uniform(0.2, 0.6)
    angles = np.sort(rng.uniform(0, 2 * math.pi, n))
    contacts = []
    for i, a in enumerate(angles):
        p = np.array([radius * math.cos(a), radius * math.sin(a), rng.uniform(-0.05, 0.05)])
        normal = tilted_normal(rng, max_tilt)
        mu = rng.uniform(0.3, 1.0)
        kind = kinds[int(rng.integers(len(kinds)))]
        common = dict(
            name=f"c{i}",
            normal=normal,
            mu=mu,
            priority=rng.uniform(0.5, 2.0) if priorities else 1.0,
            weight=rng.uniform(0.5, 2.0),
        )
        if bounds:
            common["fn_max"] = rng.uniform(50.0, 400.0)
            common["fn_min"] = rng.uniform(0.0, 5.0)
        if kind == "soft_finger":
            contacts.append(
                fd.SoftFingerContact(position=p, torsion=rng.uniform(0.005, 0.03), **common)
            )
        elif kind == "surface":
            from forcedist.contacts import contact_frame

            R = contact_frame(normal / np.linalg.norm(normal))
            hx, hy = rng.uniform(0.03, 0.1, 2)
            corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
            verts = [p + u * R[:, 0] + w * R[:, 1] for u, w in corners]
            contacts.append(fd.SurfaceContact(vertices=np.array(verts), **common))
        else:
            contacts.append(fd.PointContact(position=p, **common))
    mass = rng.uniform(5.0, 40.0)
    com = np.array([*(rng.uniform(-1, 1, 2) * radius * com_spread), rng.uniform(0.2, 0.8)])
    wrench = np.zeros(6)
    if extra_wrench:
        wrench[:3] = rng.normal(0, 0.05 * mass * 9.81, 3)
        wrench[3:] = rng.normal(0, 0.5, 3)
    body = fd.Body(mass=mass, com=com, wrench=wrench)
    return fd.DistributionProblem(tuple(contacts), body)


seeds = st.integers(min_value=0, max_value=2**31 - 1)


# ----- the ``slow`` marker ------------------------------------------------------------------
# Tests marked ``@pytest.mark.slow`` (full-size fuzz and sweep runs) are skipped unless
# ``--runslow`` is given or FORCEDIST_RUN_SLOW=1 is set; CI runs their bounded samples.
def run_slow() -> bool:
    """Whether the slow tests run (``--runslow`` sets FORCEDIST_RUN_SLOW=1 at configure)."""
    return os.environ.get("FORCEDIST_RUN_SLOW") == "1"


COMPILED_MODES = [
    False,
    pytest.param(
        True,
        marks=pytest.mark.skipif(
            importlib.util.find_spec("numba") is None, reason="numba (extra [fast]) not installed"
        ),
    ),
]
"""``compiled`` of a Distributor: the Python kernels, and the compiled ones where numba is."""


def ci_examples(full: int, ci: int) -> int:
    """A property test's hypothesis example count: ``full`` when the slow tests run, the
    bounded CI sample ``ci`` otherwise (the same derandomised draws in CI every run).
    """
    return full if run_slow() else ci


def pytest_configure(config: pytest.Config) -> None:
    _require_installed()
    if config.getoption("--runslow", default=False):
        os.environ["FORCEDIST_RUN_SLOW"] = "1"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--runslow", action="store_true", default=False, help="also run tests marked slow"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow") or run_slow():
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow or FORCEDIST_RUN_SLOW=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


# ----- shipped problem files too heavy for every CI loop ---------------------------------
# Each takes tens of seconds to solve (continuation of a friction damper's forced response,
# a thread-start sweep, seconds of simulated bouncing), so loops over every problem file
# run them only with the slow tests; their own family tests solve them in CI.
HEAVY_FILES = frozenset(
    {
        "damper_bladed_disk",
        "damper_wedge",
        "thread_m12_sweep",
        "impact_dimer_gamma08",
        "impact_dimer_gamma15",
        "impact_dimer_gamma30",
        "wheel_rail_wear",
    }
)


def file_params(files) -> list:
    """``files`` as pytest parameters, the heavy ones marked slow (:data:`HEAVY_FILES`)."""
    return [
        pytest.param(f, id=f.stem, marks=pytest.mark.slow)
        if f.stem in HEAVY_FILES
        else pytest.param(f, id=f.stem)
        for f in files
    ]
