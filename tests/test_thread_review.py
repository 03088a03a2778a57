"""Review checks of the thread family's input validation (docs/design.md §33)."""

from __future__ import annotations

import math

import pytest

import forcedist as fd
from forcedist.errors import InputError
from forcedist.thread.model import Sweep

BASE = {
    "kind": "thread",
    "mu": 0.3,
    "thread": {"designation": "M8"},
    "bolt": {"mass": 0.005},
    "start": {"roll_deg": 1.0},
}


def test_a_countersink_that_removes_the_whole_thread_is_refused():
    """A countersink cone reaching below the nut leaves no thread (the bolt would fall
    through and the start be reported ``no_contact``): an input error naming the field.
    """
    table = {**BASE, "nut": {"countersink": 0.5}}
    with pytest.raises(InputError) as err:
        fd.io.problem_from_table(table, ".")
    assert err.value.field == "nut.countersink"
    # the default and a zero countersink stay valid
    fd.io.problem_from_table({**BASE, "nut": {"countersink": 0.0}}, ".")
    fd.io.problem_from_table(BASE, ".")


@pytest.mark.parametrize(
    ("sweep", "field"),
    [
        ({"yaw_deg": [math.inf]}, "sweep.yaw_deg[0]"),
        ({"roll_deg": [1.0, 40.0]}, "sweep.roll_deg"),
        ({"offset_x": [0.0, math.nan]}, "sweep.offset_x[1]"),
    ],
)
def test_sweep_errors_name_the_file_key(sweep, field):
    """A bad sweep value names the key of the file (``sweep.yaw_deg``, not ``sweep.yaw``)."""
    table = {k: v for k, v in BASE.items() if k != "start"} | {"sweep": sweep}
    with pytest.raises(InputError) as err:
        fd.io.problem_from_table(table, ".")
    assert err.value.field == field


def test_sweep_tilt_error_shows_degrees():
    with pytest.raises(InputError) as err:
        Sweep(roll=(math.radians(40.0),))
    assert err.value.field == "sweep.roll_deg"
    assert err.value.value == [pytest.approx(40.0)]


def test_readme_lists_the_thread_family_extra_and_files():
    """The README names the ``thread`` extra, the family and every shipped thread file."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text(encoding="utf-8")
    assert "| `thread`  |" in text and '`kind = "thread"`' in text
    for path in sorted((root / "problems").glob("thread_*.toml")):
        assert f"`{path.name}`" in text, path.name


def test_sweep_headline_reports_force_view_disagreements(monkeypatch):
    """A sweep whose starts disagree (force view against geometric state) says so in its
    headline, not only in each start's ``agree`` flag (issue: report the disagreement).
    """
    import numpy as np

    from forcedist.thread import answer
    from forcedist.thread.forces import ForceView
    from forcedist.thread.states import StartAnalysis
    from forcedist.thread.sweep import summarise

    def fake_sweep(geo, starts, *args, **kw):
        out = []
        for i, st in enumerate(starts):
            view = ForceView(i == 0, np.zeros((2, 3)), five_held=True, axis_moment=0.0)
            a = StartAnalysis(st, "quasi_stable_two_point", [], None, [], np.zeros((0, 3)), view)
            a.restoring, a.agree = True, i == 0
            out.append(a)
        return summarise(out)

    monkeypatch.setattr(answer, "run_sweep", fake_sweep)
    table = {k: v for k, v in BASE.items() if k != "start"} | {"sweep": {"roll_deg": [1.0, 6.0]}}
    sol = answer.solve_thread(fd.io.problem_from_table(table, "."))
    assert sol.result.headline.endswith("disagrees with the geometric state on 1")


def test_a_nut_thinner_than_a_lead_is_refused():
    """Input gap of the review: a nut whose thread below the countersink is shorter than one
    lead (answered ``no_contact`` before) is an input error naming ``nut.height``.
    """
    from dataclasses import replace

    from forcedist.thread.geometry import ThreadGeometry
    from forcedist.thread.iso import parse_size

    geo = ThreadGeometry.iso(parse_size("M8x1.25"))
    with pytest.raises(InputError) as err:
        replace(geo, height=1e-5, countersink=0.0)
    assert err.value.field == "nut.height"
    thin = geo.lead - geo.countersink_depth  # just one lead of thread below the countersink
    assert replace(geo, height=thin * 1.001).height > 0
    # a countersink no wider than the bore is none, as documented
    assert replace(geo, countersink=geo.r_nut_crest).countersink_depth == 0.0
