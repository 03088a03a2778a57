"""Figures of thread results (matplotlib; headless, no pyplot state kept).

:func:`report_figures`: the bolt and nut in axial cross-section with the contacts, a 3-D
view of the contacts on the helix, the centre of mass's descent, and for a sweep the
state map (tilt against yaw).
"""

from __future__ import annotations

import math

import numpy as np

from .._optional import optional_import
from ..solution import Solution
from .model import ThreadProblem
from .states import STATES

with optional_import("matplotlib", "the thread figures"):
    from matplotlib.figure import Figure


def plot_section(problem: ThreadProblem, solution: Solution) -> Figure:
    """Axial section (x–z plane of the nut, bolt at its final pose) with the contacts [mm]."""
    geo = problem.geometry
    a = getattr(solution.result, "analysis", None)
    fig = Figure(figsize=(6.5, 5))
    ax = fig.subplots()
    z = np.linspace(-geo.height, 0.0, 800)
    for th, sgn in ((0.0, 1.0), (math.pi, -1.0)):
        r = geo.nut_radius(np.full_like(z, th), z)
        ax.plot(sgn * r * 1e3, z * 1e3, color="0.3", lw=1)
    if a is not None and a.pose is not None:
        zb = np.linspace(0.0, geo.length, 1200)
        for th in (0.0, math.pi):
            pts = np.column_stack([np.full_like(zb, th), zb])
            xb = np.array([geo.bolt_point(t, zz) for t, zz in pts])
            xw = a.pose.apply(xb)
            ax.plot(xw[:, 0] * 1e3, xw[:, 2] * 1e3, color="tab:blue", lw=1)
        for i, c in enumerate(a.contacts):
            ax.plot(c.point[0] * 1e3, c.point[2] * 1e3, "o", color="tab:red")
            ax.annotate(f"c{i + 1} ({c.kind})", (c.point[0] * 1e3, c.point[2] * 1e3), fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_aspect("equal")
    ax.set_ylim(-geo.height * 1e3, 3 * geo.pitch * 1e3)
    ax.set_title(f"{geo.size.designation}: section y = 0 (contacts projected)")
    return fig


def plot_helix(problem: ThreadProblem, solution: Solution) -> Figure:
    """3-D view of the nut's flank helix and the contact points with their normals [mm]."""
    geo = problem.geometry
    a = getattr(solution.result, "analysis", None)
    fig = Figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d")
    th = np.linspace(0, 2 * math.pi * geo.height / geo.lead, 600)
    r = geo.size.d2 / 2
    z = -geo.hand * 0 + geo.hand * geo.lead * th / (2 * math.pi) - geo.height
    ax.plot(r * np.cos(th) * 1e3, r * np.sin(th) * 1e3, z * 1e3, color="0.6", lw=0.8)
    if a is not None:
        for i, c in enumerate(a.contacts):
            p, n = c.point * 1e3, c.normal
            ax.scatter(*p, color="tab:red")
            ax.quiver(*p, *(n * geo.pitch * 1e3), color="tab:red")
            ax.text(*p, f"c{i + 1}", fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title("contacts on the helix (pitch-diameter helix shown)")
    return fig


def plot_descent(problem: ThreadProblem, solution: Solution) -> Figure:
    """Height of the centre of mass along the search, against the search step."""
    a = getattr(solution.result, "analysis", None)
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    if a is not None and len(a.com_path):
        ax.plot(np.arange(len(a.com_path)), a.com_path[:, 2] * 1e3, marker=".")
    ax.set_xlabel("search step (lowering, pivot about c1, pivot about c1-c2)")
    ax.set_ylabel("centre of mass z [mm]")
    ax.set_title("descent of the centre of mass")
    return fig


CATEGORIES = ("three-point, held", "three-point, slips", *STATES[1:])
"""The map's categories: the final state, a three-point state split by the force view."""


def _category(a) -> int:
    if a.state == "stable_three_point":
        return 0 if a.force is not None and a.force.held else 1
    return CATEGORIES.index(a.state)


def plot_state_map(problem: ThreadProblem, solution: Solution) -> Figure:
    """Heat map of the final state over tilt [deg] (rows) and yaw [deg] (columns).

    Three-point states are split by whether the friction cones hold the load.  A cell
    holding several starts (other pitches or offsets) shows the least good one.
    """
    sw = getattr(solution.result, "sweep", None)
    fig = Figure(figsize=(6.5, 4.5))
    ax = fig.subplots()
    if sw is not None and sw.starts:
        tilt = np.array([round(math.degrees(s.start.tilt), 9) for s in sw.starts])
        yaw = np.array([round(math.degrees(s.start.yaw), 9) for s in sw.starts])
        code = np.array([_category(s) for s in sw.starts])
        tu, yu = np.unique(tilt), np.unique(yaw)
        grid = np.full((len(tu), len(yu)), np.nan)
        for t, y, c in zip(tilt, yaw, code, strict=True):
            i, j = int(np.searchsorted(tu, t)), int(np.searchsorted(yu, y))
            grid[i, j] = c if np.isnan(grid[i, j]) else max(grid[i, j], c)
        im = ax.imshow(
            grid, origin="lower", aspect="auto", cmap="viridis", vmin=0, vmax=len(CATEGORIES) - 1,
            extent=(-0.5, len(yu) - 0.5, -0.5, len(tu) - 0.5), interpolation="nearest",
        )  # fmt: skip
        ax.set_xticks(range(len(yu)), [f"{y:g}" for y in yu])
        ax.set_yticks(range(len(tu)), [f"{t:.3g}" for t in tu])
        cb = fig.colorbar(im, ax=ax, ticks=range(len(CATEGORIES)))
        cb.ax.set_yticklabels(CATEGORIES, fontsize=7)
    ax.set_xlabel("yaw [deg]")
    ax.set_ylabel("tilt [deg]")
    ax.set_title("contact-state map")
    return fig


def report_figures(problem: ThreadProblem, solution: Solution) -> list[tuple[str, Figure]]:
    """The report's figures (the first is the ``.png``/``.svg`` report)."""
    if getattr(solution.result, "sweep", None) is not None:
        return [("contact-state map", plot_state_map(problem, solution))]
    return [
        ("cross-section with contacts", plot_section(problem, solution)),
        ("contacts on the helix", plot_helix(problem, solution)),
        ("descent of the centre of mass", plot_descent(problem, solution)),
    ]
