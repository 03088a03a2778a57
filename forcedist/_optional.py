"""Optional packages: which extra provides each, and one way to import them.

``pip install forcedist`` installs what the distribution family needs (numpy, scipy,
Clarabel, tomli-w).  Everything else is an extra (docs/design.md §Architecture)::

    robot    pin (Pinocchio), tqdm: robot stances, rolling, dynamics
    fixture  casadi, tqdm: the fixture family
    report   matplotlib, contourpy: reports and figures
    cvxpy    cvxpy: the cvxpy backend and the bench baselines
    qp       qpsolvers, osqp: the qpsolvers backend
    robots   example-robot-data: its robot models
    fast     numba: the Distributor's compiled kernels
    all      all of the above

A module that needs an optional package imports it inside :func:`optional_import`, so a
missing one raises :class:`~forcedist.errors.MissingExtraError` naming the extra to install,
while an import fault *inside* an installed package is raised unchanged.
"""

from __future__ import annotations

import contextlib
import importlib.util
from collections.abc import Iterator

from .errors import MissingExtraError

EXTRAS: dict[str, str] = {
    "pinocchio": "robot",
    "casadi": "fixture",
    "matplotlib": "report",
    "contourpy": "report",
    "cvxpy": "cvxpy",
    "qpsolvers": "qp",
    "osqp": "qp",
    "example_robot_data": "robots",
    "distributed": "dask",
    "klampt": "bench",
    "cdd": "cwc",
    "numba": "fast",
}
"""Importable top-level package -> the extra of ``forcedist`` that installs it."""


def available(package: str) -> bool:
    """Whether the top-level ``package`` can be imported here (it is not imported)."""
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):
        return False


def extra_for(package: str) -> str:
    """The extra that installs ``package`` (``all`` for one not in :data:`EXTRAS`)."""
    return EXTRAS.get(package, "all")


@contextlib.contextmanager
def optional_import(package: str, purpose: str, extra: str | None = None) -> Iterator[None]:
    """Run the block's ``import`` statements, turning a missing ``package`` into an error.

    A missing ``package`` raises :class:`~forcedist.errors.MissingExtraError`.

    Parameters
    ----------
    package
        Top-level importable name, e.g. ``"matplotlib"``.
    purpose
        What needs it, for the message, e.g. ``"the report"``.
    extra
        The extra to name (default: :data:`EXTRAS` of ``package``).

    Raises
    ------
    MissingExtraError
        When ``package`` (not one of its own dependencies) cannot be imported.
    """
    name = extra or extra_for(package)
    if not available(package):
        raise MissingExtraError(package, name, purpose)
    try:
        yield
    except ImportError as err:
        if (err.name or "").partition(".")[0] != package:
            raise
        raise MissingExtraError(package, name, purpose) from err
