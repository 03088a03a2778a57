"""``pip install forcedist`` without extras: the core solves, a missing extra is named.

A fresh virtual environment per test would take minutes, so the installed interpreter is
run in a subprocess with an import blocker on ``sys.meta_path`` that makes every optional
package look absent (as Python reports a missing module: ``ModuleNotFoundError`` with its
``name``).  The extras in ``pyproject.toml`` are checked against the table that names them
in the errors (:data:`forcedist._optional.EXTRAS`).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from forcedist._optional import EXTRAS

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
BLOCKED = (
    "cvxpy",
    "qpsolvers",
    "osqp",
    "casadi",
    "pinocchio",
    "pin",
    "matplotlib",
    "contourpy",
    "tqdm",
    "example_robot_data",
)

BLOCKER = textwrap.dedent(f"""
    import json, sys
    BLOCKED = {BLOCKED!r}

    class Blocker:
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
            return None

    sys.meta_path.insert(0, Blocker())
    from forcedist.cli import main
""")


def _run(code: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", BLOCKER + textwrap.dedent(code)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_the_core_solves_quadruped_flat_without_any_extra():
    run = _run("""
        code = main(["solve", "problems/quadruped_flat.toml", "--json"])
        loaded = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
        print(json.dumps({"code": code, "loaded": loaded}), file=sys.stderr)
    """)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["status"] == "optimal"
    assert out["residual"] < 1e-8
    # vertical gravity on flat ground: the four feet carry the weight (30 kg)
    assert sum(f[2] for f in out["forces"]) == pytest.approx(30.0 * 9.81, rel=1e-6)
    tail = json.loads(run.stderr.strip().splitlines()[-1])
    assert tail == {"code": 0, "loaded": []}


def test_report_without_matplotlib_names_the_extra(tmp_path):
    out = tmp_path / "report.html"
    run = _run(f"""
        sys.exit(main(["report", "problems/quadruped_flat.toml", "-o", {str(out)!r}]))
    """)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert "not installed: pip install 'forcedist[report]'" in lines[0]
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("file", "extra"),
    [
        ("rolling_vgroove_level.toml", "robot"),
        ("robot_torque_bound.toml", "robot"),
        ("fixture_321.toml", "fixture"),
    ],
)
def test_a_family_without_its_extra_names_it(file, extra):
    run = _run(f"""
        sys.exit(main(["solve", "problems/{file}", "--json"]))
    """)
    assert run.returncode == 2, run.stderr
    assert run.stdout == ""
    assert f"pip install 'forcedist[{extra}]'" in run.stderr


def test_a_missing_solver_backend_names_its_extra():
    run = _run("""
        for solver, cone in (("cvxpy", "exact"), ("qpsolvers", "pyramid")):
            main(["solve", "problems/quadruped_flat.toml", "--solver", solver, "--cone", cone])
    """)
    assert "pip install 'forcedist[cvxpy]'" in run.stderr
    assert "pip install 'forcedist[qp]'" in run.stderr


def test_bench_skips_the_baselines_whose_packages_are_missing():
    run = _run("""
        from forcedist.bench import run_bench
        notes = []
        rows = run_bench(repeat=1, only=["min_norm/quadruped_flat"], on_skip=notes.append)
        print(json.dumps({"methods": [r.method for r in rows], "notes": notes}))
    """)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert "forcedist Distributor.solve" in out["methods"]
    assert not any("cvxpy" in m or "qpsolvers" in m for m in out["methods"])
    notes = "\n".join(out["notes"])
    for named in (
        "the fixture family's cases",
        "forcedist[fixture]",
        "forcedist.distribution.robot.bench",
        "forcedist[robot]",
        "forcedist[cvxpy]",
        "forcedist[qp]",
    ):
        assert named in notes, notes


def _requirement_names(reqs: list[str]) -> set[str]:
    import re

    return {re.split(r"[<>=\[ ;]", r, maxsplit=1)[0].lower() for r in reqs}


def test_the_extras_in_pyproject_install_what_the_errors_name():
    extras = PYPROJECT["project"]["optional-dependencies"]
    core = _requirement_names(PYPROJECT["project"]["dependencies"])
    distribution = {
        "pinocchio": "pin",
        "example_robot_data": "example-robot-data",
        "cdd": "pycddlib-standalone",
    }
    for module, extra in EXTRAS.items():
        name = distribution.get(module, module)
        assert name in _requirement_names(extras[extra]), (module, extra)
        assert name not in core, f"{name} is optional, not core"
    assert core == {"numpy", "scipy", "clarabel", "tomli-w"}
    everything = set().union(
        *(
            _requirement_names(extras[e])
            for e in ("robot", "fixture", "report", "cvxpy", "qp", "cwc", "thread", "dask", "fast")
        )
    )
    (all_req,) = extras["all"]
    assert all_req.startswith("forcedist[")
    named = set(all_req.removeprefix("forcedist[").removesuffix("]").split(","))
    assert everything == set().union(*(_requirement_names(extras[e]) for e in named))


def test_the_version_has_one_source():
    import forcedist

    assert forcedist.__version__ == PYPROJECT["project"]["version"]
    assert "version" not in PYPROJECT["project"].get("dynamic", [])
    init = (ROOT / "forcedist" / "__init__.py").read_text()
    assert PYPROJECT["project"]["version"] not in init


def test_the_license_is_the_declared_one():
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "forcedist developers" in text
