"""Thread problem files (``kind = "thread"``): reading and writing tables (docs/design.md §33).

::

    kind = "thread"
    mu = 0.15
    push = 2.0
    [thread]   # designation = "M8x1.25", class = "6H/6g", hand = "right", starts = 1
    [bolt]     # length, chamfer, chamfer_angle_deg, mass
    [nut]      # height, countersink, countersink_angle_deg
    [start]    # roll_deg, pitch_deg, yaw_deg, offset = [x, y], depth   (or [sweep] lists)

Every table is checked against :data:`.keys.SCHEMA`; docs/toml_reference.md lists the keys.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import _validate as v
from ..errors import InputError
from ..tables import header_text, require, table_header
from . import keys
from .model import Sweep, ThreadProblem
from .states import Start


def _table(table: Mapping[str, Any], name: str, schema) -> dict[str, Any]:
    t = table.get(name, {})
    schema.check(t, name)
    return schema.with_defaults(t)


def _start(t: Mapping[str, Any]) -> Start:
    off = v.real_array("start.offset", t["offset"], "2 numbers").reshape(-1)
    if off.shape != (2,):
        raise InputError("start.offset", "must be 2 numbers [x, y]", t["offset"])
    return Start(
        math.radians(t["roll_deg"]),
        math.radians(t["pitch_deg"]),
        math.radians(t["yaw_deg"]),
        (float(off[0]), float(off[1])),
        None if t.get("depth") is None else float(t["depth"]),
    )


def _numbers(t: Mapping[str, Any], key: str) -> tuple[float, ...]:
    arr = v.real_array(f"sweep.{key}", t[key], "a list of numbers").reshape(-1)
    if not arr.size:
        raise InputError(f"sweep.{key}", "must not be empty", t[key])
    return tuple(float(x) for x in arr)


def thread_from_table(table: Mapping[str, Any], base_dir: Path) -> ThreadProblem:
    """A :class:`ThreadProblem` from a ``kind = "thread"`` table (``base_dir`` unused)."""
    keys.TOP.check(table, "")
    name, description = header_text(table)
    th = _table(table, "thread", keys.THREAD)
    require(th, "designation", "thread")
    bolt = _table(table, "bolt", keys.BOLT)
    nut = _table(table, "nut", keys.NUT)
    start = sweep = None
    stop = "final"
    if "start" in table and "sweep" in table:
        raise InputError("sweep", "give [start] or [sweep], not both")
    if "start" in table:
        st = _table(table, "start", keys.START)
        start, stop = _start(st), st["stop"]
    elif "sweep" in table:
        s = _table(table, "sweep", keys.SWEEP)
        sweep = Sweep(
            tuple(math.radians(x) for x in _numbers(s, "roll_deg")),
            tuple(math.radians(x) for x in _numbers(s, "pitch_deg")),
            tuple(math.radians(x) for x in _numbers(s, "yaw_deg")),
            _numbers(s, "offset_x"),
            _numbers(s, "offset_y"),
        )
    else:
        raise InputError("start", "is required (or [sweep])")
    top = keys.TOP.with_defaults(table)
    return ThreadProblem(
        designation=th["designation"],
        mass=bolt["mass"],
        mu=table["mu"],
        tolerance_class=th["class"],
        hand=th["hand"],
        starts=th["starts"],
        push=top["push"],
        length=bolt.get("length"),
        chamfer=bolt.get("chamfer"),
        chamfer_angle=math.radians(bolt["chamfer_angle_deg"]),
        height=nut.get("height"),
        countersink=nut.get("countersink"),
        countersink_angle=math.radians(nut["countersink_angle_deg"]),
        start=start,
        sweep=sweep,
        mesh_deflection_deg=top["mesh_deflection_deg"],
        stop=stop,
        name=name,
        description=description,
    )


def thread_to_table(p: ThreadProblem) -> dict[str, Any]:
    """The TOML table of a thread problem."""
    g = p.geometry
    table = table_header("thread", p)
    table["mu"] = p.mu
    table["push"] = p.push
    table["mesh_deflection_deg"] = p.mesh_deflection_deg
    table["thread"] = {
        "designation": p.designation,
        "class": p.tolerance_class,
        "hand": p.hand,
        "starts": p.starts,
    }
    table["bolt"] = {
        "length": g.length,
        "chamfer": g.chamfer,
        "chamfer_angle_deg": math.degrees(p.chamfer_angle),
        "mass": p.mass,
    }
    table["nut"] = {
        "height": g.height,
        "countersink": g.countersink,
        "countersink_angle_deg": math.degrees(p.countersink_angle),
    }
    if p.start is not None:
        table["start"] = {**p.start.to_dict(), "stop": p.stop}
    elif p.sweep is not None:
        s = p.sweep
        table["sweep"] = {
            "roll_deg": [math.degrees(x) for x in s.roll],
            "pitch_deg": [math.degrees(x) for x in s.pitch],
            "yaw_deg": [math.degrees(x) for x in s.yaw],
            "offset_x": list(s.offset_x),
            "offset_y": list(s.offset_y),
        }
    return table
